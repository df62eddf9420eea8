"""Execute every notebook and store it with its outputs, so that it reads on the
repository page; stamp it with a hash of its code cells, which the tests compare with the
code to see that the stored outputs are current.

    python notebooks/regenerate.py            # after changing a notebook (or recopt)

Needs ``pip install '.[notebooks]'``.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def code_hash(nb) -> str:  # type: ignore[no-untyped-def]
    """sha256 of the notebook's code cells, in order (what its outputs come from)."""
    h = hashlib.sha256()
    for cell in nb.cells:
        if cell.cell_type == "code":
            h.update(cell.source.encode("utf-8"))
            h.update(b"\0")
    return h.hexdigest()


def main() -> int:
    import nbclient
    import nbformat

    import recopt
    from recopt._atomic import atomic_open

    for path in sorted(HERE.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        client = nbclient.NotebookClient(nb, timeout=1200, kernel_name="python3",
                                         resources={"metadata": {"path": str(HERE)}})
        client.execute()
        nb.metadata["recopt"] = {"code_sha256": code_hash(nb),
                                 "recopt_version": recopt.__version__}
        with atomic_open(path, "w", encoding="utf-8") as fh:  # a failed write keeps the old
            nbformat.write(nb, fh)
        print(f"{path.name}: executed and stored with outputs", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
