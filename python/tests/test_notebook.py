"""The example notebook (python/examples/gnomon.ipynb) runs from top to bottom against the
installed package, and is kept in git with its outputs stripped."""

import os
import pathlib

import pytest

NOTEBOOK = pathlib.Path(__file__).resolve().parents[1] / "examples" / "gnomon.ipynb"


def _nb():
    if os.environ.get("CI"):
        import nbclient
        import nbformat
    else:
        nbformat = pytest.importorskip("nbformat")
        nbclient = pytest.importorskip("nbclient")
    return nbformat, nbclient


def test_the_notebook_is_kept_without_outputs_as_its_generator_writes_it(tmp_path):
    import subprocess
    import sys
    nbformat, _ = _nb()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    made = tmp_path / "made.ipynb"
    subprocess.run([sys.executable, str(NOTEBOOK.with_name("make_notebook.py")), str(made)], check=True)
    assert [c.source for c in nbformat.read(made, as_version=4).cells] == [c.source for c in nb.cells]
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) >= 6
    assert all(not c.outputs and c.execution_count is None for c in code)


def test_the_notebook_runs_without_an_error(tmp_path):
    nbformat, nbclient = _nb()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    # Its figures were drawn: the paper's loop, the sweep, the phase plane.
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 3
    text = "".join(o.get("text", "") for o in outputs)
    assert "minimal duration 5.634953 s" in text and "converged" in text
