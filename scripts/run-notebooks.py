"""Executes every notebook in examples/notebooks with nbclient, in the
Python that runs this script (the .venv scripts/setup-python.sh makes, with
trilimb, matplotlib, nbclient and ipykernel), and fails on any cell's error.
The notebooks in git stay as they are, without outputs: each runs from a
copy in memory.

    .venv/bin/python scripts/run-notebooks.py [NOTEBOOK...]
"""

import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "examples" / "notebooks"


def main(paths):
    paths = [Path(p) for p in paths] or sorted(NOTEBOOKS.glob("*.ipynb"))
    if not paths:
        sys.exit(f"run-notebooks: no notebooks in {NOTEBOOKS}")
    failed = 0
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(
            nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
        )
        start = time.perf_counter()
        try:
            client.execute()
            print(f"run-notebooks: {path.name}: {len(nb.cells)} cells in {time.perf_counter() - start:.1f} s")
        except CellExecutionError as e:
            failed += 1
            print(f"run-notebooks: {path.name}: FAILED\n{e}", file=sys.stderr)
    if failed:
        sys.exit(f"run-notebooks: {failed} of {len(paths)} notebooks failed")


if __name__ == "__main__":
    main(sys.argv[1:])
