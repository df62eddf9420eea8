"""Write docs/features.md: the family × feature matrix of recopt.features.

Run ``python docs/regenerate_features.py`` after adding a feature; tests/test_features.py
checks that the page holds the matrix and walks every cell.
"""

from __future__ import annotations

from pathlib import Path

from recopt._atomic import write_text
from recopt.features import matrix_table

PAGE = Path(__file__).resolve().parent / "features.md"

INTRO = """# Both families, feature by feature

Every public feature, for each model family: ✓ where it runs, the reason where it is refused
(the phrase its error message gives). Generated from the registries — the fit's arguments,
the allocation methods, the feasibility studies, the C export's precisions, the CLI's
commands — by `recopt.features` (`python docs/regenerate_features.py`);
`tests/test_features.py` runs every cell: a ✓ must run on a fitted model of that family
(the virtual sREC for linear, the virtual muscle pair for spline, both with a hysteresis
band), a refusal must raise its reason. The CLI's `demo`, `experiment` and `bench` take no
model file and are the same for both (tests/test_cli.py).

"""


def main() -> None:
    write_text(PAGE, INTRO + matrix_table(), encoding="utf-8")
    print(f"wrote {PAGE}")


if __name__ == "__main__":
    main()
