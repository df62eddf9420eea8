"""Code generation: the model and the exact allocator as dependency-free C (double or
single precision), a compiled allocator for Python built from it, the comparison of the
two precisions, and a run on an emulated Cortex-M4F."""

from ._build import CompiledLibrary
from ._compile_library import compile_library
from ._compiler import find_c_compiler
from ._cortex_m4 import TargetRun, cortex_m4_unavailable, run_cortex_m4
from ._export import PRECISIONS, comment_text, export_c, generate_c
from ._precision import PrecisionComparison, compare_precisions

__all__ = ["PRECISIONS", "CompiledLibrary", "PrecisionComparison", "TargetRun", "comment_text",
           "compare_precisions", "compile_library", "cortex_m4_unavailable", "export_c",
           "find_c_compiler", "generate_c", "run_cortex_m4"]
