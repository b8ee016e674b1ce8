"""`python -m sil ... | head`: a reader that closes the pipe early ends the command without a traceback."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _closed_stdout(args: list[str]) -> tuple[int, str]:
    proc = subprocess.Popen([sys.executable, "-m", "sil", *args], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()                 # before the interpreter has even imported sil.cli
    err = proc.stderr.read().decode()
    return proc.wait(timeout=60), err


def test_run_into_a_closed_pipe_is_quiet_and_keeps_its_results(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code, err = _closed_stdout(["run", "sil/scenarios/paper.toml", "--hours", "0.01", "--out", str(out),
                                "--no-figures", "--no-progress", "--transport", "inproc"])
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert code == 141
    assert (out / "summary.json").is_file() and (out / "timeseries.csv").is_file()


def test_errors_still_reach_stderr_with_their_status() -> None:
    code, err = _closed_stdout(["plot", str(ROOT / "no-such-results-folder")])
    assert code == 2
    assert "no timeseries.csv here" in err
