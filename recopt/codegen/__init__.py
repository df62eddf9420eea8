"""Code generation: the model and the exact allocator as dependency-free C (and a compiled
allocator for Python built from it)."""

from ._build import CompiledLibrary, compile_library, find_c_compiler
from ._export import comment_text, export_c, generate_c

__all__ = ["CompiledLibrary", "comment_text", "compile_library", "export_c", "find_c_compiler",
           "generate_c"]
