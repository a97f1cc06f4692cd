"""gradcomp.run: the command's run directory, progress, and a clean stop on
KeyboardInterrupt (a progress callback raising it, or SIGINT as Ctrl-C sends it) that
leaves the interpreter usable and the run resumable."""
import os
import signal
import sqlite3
import time

import pytest

import gradcomp
from conftest import TINY, cli

# Many cheap trials (lls only, 20 + 10 samples), so that a stop lands mid-run.
MANY = TINY.replace("repetitions = 3", "repetitions = 400").replace('names = ["lls", "ceres"]', 'names = ["lls"]') \
    .replace("test_samples = 30", "test_samples = 10").replace('"noise.sigma_nT" = [0.0, 1.0]', '"noise.sigma_nT" = [1.0]')


def done_trials(run_dir):
    con = sqlite3.connect(f"file:{run_dir}/results.sqlite?mode=ro", uri=True)
    try:
        return con.execute("SELECT count(*) FROM done").fetchone()[0]
    finally:
        con.close()


def test_run_writes_the_command_s_run_directory(tiny):
    cli("run", "e.toml", "--out", "cli-run", "--quiet", "--threads", "2", cwd=tiny)
    seen = []
    run = gradcomp.run("e.toml", out="py-run", threads=1, progress=lambda d, t: seen.append((d, t)), report=True)
    assert run.dir.name == "py-run" and run.report == run.dir / "report.html" and run.report.is_file()
    mine, theirs = run.trials(), gradcomp.read_results("cli-run")
    assert len(mine) == 2 * 3 * 2 * 2  # points x repetitions x modes x estimators
    timing = [c for c in mine.columns if c.startswith("solve_s")]
    assert mine.drop(columns=timing).equals(theirs.drop(columns=timing))
    assert set(run.summary()["estimator"]) == {"lls", "ceres"}
    assert "| lls | reference |" in run.table() and "\\begin{tabular}" in run.table("latex")
    # Progress: counts of finished trials, never decreasing, ending at the total.
    assert seen and seen[-1] == (6, 6)
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))


def test_run_refuses_to_overwrite_like_the_command(tiny):
    gradcomp.run("e.toml", out="r")
    with pytest.raises(gradcomp.InputError) as e:
        gradcomp.run("e.toml", out="r")
    assert "use --resume" in str(e.value) or "resume" in str(e.value)


def test_keyboard_interrupt_from_progress_stops_the_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "many.toml").write_text(MANY)
    calls = []

    def progress(done, total):
        calls.append(done)
        if done >= 1:
            raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        gradcomp.run("many.toml", out="r", threads=1, progress=progress, poll_s=0.005)
    stopped = done_trials("r")
    assert 1 <= stopped < 400, stopped
    # The interpreter is usable: Python's handler is back, the run resumes to the end.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    run = gradcomp.run("many.toml", out="r", resume=True)
    assert done_trials(run.dir) == 400 and len(run.trials()) == 400 * 2
    assert time.monotonic() - t0 < 60


def test_sigint_stops_the_run_like_ctrl_c(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "many.toml").write_text(MANY)
    sent = []

    def progress(done, total):
        if done >= 1 and not sent:
            sent.append(done)
            os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C sends

    with pytest.raises(KeyboardInterrupt):
        gradcomp.run("many.toml", out="r", threads=2, progress=progress, poll_s=0.005)
    assert 1 <= done_trials("r") < 400
    # Ctrl-C still reaches Python afterwards (its C-level handler was restored).
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)
    assert gradcomp.estimators()  # and the module still works


def test_ctrl_c_during_a_solve_raises_when_the_solve_returns(tiny):
    # One estimator solve cannot be interrupted (calibrate's docstring): it runs with the
    # GIL released, to its time budget here, and the KeyboardInterrupt comes after it.
    import threading
    rec = gradcomp.read_recording("rec.csv")
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        gradcomp.calibrate(rec, array="e.toml", mode="constraint", estimator="ga",
                           settings={"generations": 10**7}, time_budget_s=1.0)
    elapsed = time.monotonic() - t0
    timer.join()
    assert 0.9 <= elapsed < 30, elapsed  # the solve ran to its budget, then the interrupt
    assert gradcomp.calibrate(rec, array="e.toml", mode="constraint", estimator="lls").status == "converged"
