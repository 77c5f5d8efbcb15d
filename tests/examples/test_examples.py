"""Every example script runs, and the quickstart notebook executes cell by cell."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
NETWORK = {"openai_or_local_server.py"}
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py"))


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENAI_")}
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


def test_the_examples_are_found() -> None:
    assert {"quickstart.py", "custom_cost_term.py", "episode_metrics.py"} <= set(SCRIPTS)


@pytest.mark.parametrize("name", SCRIPTS)
def test_example_script_runs(name: str, tmp_path: Path) -> None:
    args = [str(EXAMPLES / name)]
    if name == "plot_trajectories.py":
        pytest.importorskip("matplotlib", reason="plotting example needs heyrobot[plot]")
        args.append(str(tmp_path / "plot.png"))
    result = _run(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    if name in NETWORK:
        # Without a key or endpoint the example must say so instead of failing or hanging.
        assert "set OPENAI_API_KEY" in result.stdout
    else:
        assert result.stdout.strip(), f"{name} printed nothing"
    if name == "plot_trajectories.py":
        assert (tmp_path / "plot.png").stat().st_size > 10_000


def test_quickstart_notebook_executes(tmp_path: Path) -> None:
    notebook = json.loads((EXAMPLES / "quickstart.ipynb").read_text(encoding="utf-8"))
    cells = [c for c in notebook["cells"] if c["cell_type"] == "code"]
    assert len(cells) >= 3
    script = tmp_path / "notebook.py"
    script.write_text(
        "\n\n".join("".join(cell["source"]) for cell in cells) + "\n", encoding="utf-8"
    )
    result = _run([str(script)], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "success=True" in result.stdout
    assert "collisions=0" in result.stdout
