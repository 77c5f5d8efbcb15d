"""The notebook and the docs' picture scripts write into a folder of their own (a new
temporary one unless told), never into the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _snapshot(*folders: Path) -> dict[str, float]:
    """Every file under ``folders`` with its modification time."""
    return {str(p): p.stat().st_mtime for f in folders for p in f.rglob("*") if p.is_file()}


def _run(args: list[str], cwd: Path, tmp: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENAI_")}
    env.update(MPLBACKEND="Agg", TMPDIR=str(tmp))  # where tempfile makes its folders
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


@pytest.mark.slow
def test_the_notebook_writes_into_a_temporary_folder(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="the notebook plots (heyrobot[plot])")
    pytest.importorskip("PIL", reason="the notebook writes a GIF (heyrobot[viz])")
    notebook = json.loads((ROOT / "examples" / "quickstart.ipynb").read_text(encoding="utf-8"))
    script = tmp_path / "notebook.py"
    script.write_text(
        "\n\n".join("".join(c["source"]) for c in notebook["cells"] if c["cell_type"] == "code")
        + "\n",
        encoding="utf-8",
    )
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    before = _snapshot(ROOT / "examples")
    result = _run([str(script)], ROOT / "examples", temporary)  # run where the notebook is
    assert result.returncode == 0, result.stderr[-3000:]
    assert _snapshot(ROOT / "examples") == before
    (folder,) = temporary.glob("heyrobot-quickstart-*")
    assert f"outputs in {folder}" in result.stdout
    written = {p.name for p in folder.iterdir()}
    assert written == {"quickstart.png", "quickstart.gif", "quickstart.episode.npz"}


@pytest.mark.slow
def test_the_docs_scripts_leave_the_docs_alone_unless_asked(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="the pictures need heyrobot[plot]")
    pytest.importorskip("PIL", reason="the GIF needs heyrobot[viz]")
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    before = _snapshot(ROOT / "docs")
    gif = _run(
        [str(ROOT / "docs" / "make_demo_gif.py"), "--max-time", "1", "--max-frames", "3"],
        ROOT,
        temporary,
    )
    assert gif.returncode == 0, gif.stderr[-3000:]
    (written,) = temporary.glob("heyrobot-demo-*/demo.gif")
    assert f"wrote {written}" in gif.stdout
    images = _run([str(ROOT / "docs" / "make_simulator_images.py")], ROOT, temporary)
    assert images.returncode == 0, images.stderr[-3000:]
    (folder,) = temporary.glob("heyrobot-images-*")
    assert f"pictures in {folder}" in images.stdout
    assert (folder / "scenario_corridor.png").stat().st_size > 1000
    assert _snapshot(ROOT / "docs") == before
    both = _run(
        [str(ROOT / "docs" / "make_simulator_images.py"), "a", "--out", "b"], ROOT, tmp_path
    )
    assert both.returncode == 2 and "once" in both.stderr
