#!/usr/bin/env python3
"""Runs the shell examples of the documentation, as a reader would type them.

    scripts/doc_examples.py [--gradcomp PATH] [--list] [--keep] FILE.md...

Every fenced block marked ``sh``, ``bash``, ``shell`` or ``console`` whose first command
starts with ``gradcomp`` or a script (``scripts/…``, ``./scripts/…``, ``python3
scripts/…``) is an example. The examples of one file run in order, in one fresh
temporary directory that holds links to the project's source folders and a copy of
``results/`` (so an example may write there without touching the tree), with the
``gradcomp`` binary first on PATH.

In a ``console`` block, lines starting with ``$ `` are commands and the lines after
one, up to the next command, are its shown output: the command's output (stdout and
stderr) must contain those lines in that order, compared with runs of white space
folded (other lines may come between them; a line ``...`` marks omitted output).
Other blocks are run and must succeed.

An HTML comment right before a block (blank lines between are fine) changes how it runs:

    <!-- example: skip REASON -->          not run (say why; use sparingly)
    <!-- example: replace OLD NEW -->      run with the text OLD replaced by NEW (e.g. a
                                           large experiment by a tiny one); may repeat
    <!-- example: exit N -->               every command of the block must exit with N
                                           (the examples of error messages)

Exit status: 0 when every example passed, 1 when one failed, 2 for bad usage or a
malformed directive. Prints one line per example and the failures in full.
"""
import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LANGS = {"sh", "bash", "shell", "console"}
DIRECTIVE = re.compile(r"^\s*<!--\s*example:\s*(skip|replace|exit)\b(.*?)-->\s*$")
SCRIPT_START = re.compile(r"^(gradcomp\b|\.?/?scripts/|python3\s+\.?/?scripts/)")
# Folders a reader's working copy has; results/ is copied, build/ is not needed.
LINKED = ("experiments", "estimators", "model", "scripts", "tests", "docs", "bench", "CMakeLists.txt",
          "CMakePresets.json", "README.md")
TIMEOUT_S = 600


class Usage(Exception):
    pass


class Example:
    def __init__(self, path, line, lang, body, directives):
        self.path, self.line, self.lang = path, line, lang
        self.seconds = 0.0
        self.skip = None
        self.replace = []
        self.exit = 0
        for kind, arg, at in directives:
            if kind == "skip":
                self.skip = arg.strip() or "no reason given"
            elif kind == "replace":
                parts = shlex.split(arg)
                if len(parts) != 2:
                    raise Usage(f"{path}:{at}: 'example: replace' takes two words, OLD and NEW")
                self.replace.append(tuple(parts))
            else:
                try:
                    self.exit = int(arg.strip())
                except ValueError:
                    raise Usage(f"{path}:{at}: 'example: exit' takes an exit status") from None
        self.steps = self.parse(body)  # [(command, expected lines or None)]

    def parse(self, body):
        steps = []
        if self.lang == "console":
            cmd, out = None, []
            lines = body.splitlines()
            i = 0
            while i < len(lines):
                ln = lines[i]
                if ln.startswith("$ "):
                    if cmd is not None:
                        steps.append((cmd, out))
                    cmd, out = ln[2:], []
                    while cmd.endswith("\\") and i + 1 < len(lines):
                        i += 1
                        cmd = cmd[:-1] + " " + lines[i].strip()
                elif cmd is not None:
                    out.append(ln)
                i += 1
            if cmd is not None:
                steps.append((cmd, out))
        else:
            cur = ""
            for ln in body.splitlines():
                if not cur and (not ln.strip() or ln.lstrip().startswith("#")):
                    continue
                cur += ln.rstrip()
                if cur.endswith("\\"):
                    cur = cur[:-1] + " "
                    continue
                steps.append((cur.strip(), None))
                cur = ""
            if cur.strip():
                steps.append((cur.strip(), None))
        return steps

    @property
    def runnable(self):
        return bool(self.steps) and bool(SCRIPT_START.match(self.steps[0][0]))

    def label(self):
        return f"{self.path}:{self.line}"


def examples_of(path):
    text = Path(path).read_text(encoding="utf-8")
    lines = text.splitlines()
    out, pending = [], []
    i = 0
    while i < len(lines):
        ln = lines[i]
        m = DIRECTIVE.match(ln)
        if m:
            pending.append((m.group(1), m.group(2), i + 1))
            i += 1
            continue
        fence = re.match(r"^(\s*)(```+|~~~+)\s*([\w+-]*)", ln)
        if fence:
            ticks, lang, start = fence.group(2), fence.group(3).lower(), i + 1
            body = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith(ticks):
                body.append(lines[i][len(fence.group(1)):] if lines[i].startswith(fence.group(1)) else lines[i])
                i += 1
            if i >= len(lines):
                raise Usage(f"{path}:{start}: code block not closed")
            if lang in LANGS:
                out.append(Example(path, start, lang, "\n".join(body), pending))
            elif pending:
                raise Usage(f"{path}:{pending[0][2]}: an example directive before a block that is not sh/console")
            pending = []
            i += 1
            continue
        if ln.strip() and pending:
            raise Usage(f"{path}:{pending[0][2]}: an example directive must come right before a code block")
        i += 1
    if pending:
        raise Usage(f"{path}:{pending[0][2]}: an example directive at the end of the file, before no block")
    return out


def norm(s):
    return " ".join(s.split())


def output_matches(expected, actual):
    """The expected lines appear in actual in this order (other lines may come between);
    '...' lines only mark omitted output. Returns (ok, the first line not found)."""
    act = [norm(a) for a in actual.splitlines()]
    pos = 0
    for e in (norm(e) for e in expected):
        if not e or e == "...":
            continue
        while pos < len(act) and act[pos] != e:
            pos += 1
        if pos == len(act):
            return False, e
        pos += 1
    return True, None


def make_workdir(gradcomp):
    d = Path(tempfile.mkdtemp(prefix="gradcomp-doc-"))
    for name in LINKED:
        if (ROOT / name).exists():
            (d / name).symlink_to(ROOT / name)
    if (ROOT / "results").is_dir():
        shutil.copytree(ROOT / "results", d / "results", ignore=shutil.ignore_patterns("*.lock", "*-wal", "*-shm"))
    bindir = d / ".bin"
    bindir.mkdir()
    (bindir / "gradcomp").symlink_to(Path(gradcomp).resolve())
    return d, bindir


def run_file(path, gradcomp, keep):
    examples = examples_of(path)
    results = []
    if not any(ex.runnable and not ex.skip for ex in examples):  # nothing to run: no directory
        return [(ex, "skip", ex.skip) for ex in examples if ex.runnable]
    workdir, bindir = make_workdir(gradcomp)
    env = dict(os.environ, PATH=f"{bindir}:{os.environ.get('PATH', '')}")
    try:
        for ex in examples:
            if not ex.runnable:
                continue
            if ex.skip:
                results.append((ex, "skip", ex.skip))
                continue
            failure = None
            started = time.monotonic()
            for cmd, expected in ex.steps:
                for old, new in ex.replace:
                    cmd = cmd.replace(old, new)
                try:
                    p = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], cwd=workdir, env=env,
                                       stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                       timeout=TIMEOUT_S)
                    out = p.stdout.decode("utf-8", "replace")
                    code = p.returncode
                except subprocess.TimeoutExpired:
                    failure = f"$ {cmd}\n  timed out after {TIMEOUT_S} s"
                    break
                if code != ex.exit:
                    failure = f"$ {cmd}\n  exit status {code}, expected {ex.exit}\n{indent(out)}"
                    break
                if expected:
                    ok, missing = output_matches(expected, out)
                    if not ok:
                        failure = f"$ {cmd}\n  shown output line not found: {missing!r}\n  actual output:\n{indent(out)}"
                        break
            ex.seconds = time.monotonic() - started
            results.append((ex, "FAIL" if failure else "ok", failure))
    finally:
        if keep:
            print(f"kept {workdir}")
        else:
            shutil.rmtree(workdir, ignore_errors=True)
    return results


def indent(text, n=4):
    lines = text.splitlines()[-40:]
    return "\n".join(" " * n + ln for ln in lines)


def main(argv):
    ap = argparse.ArgumentParser(description="Run the shell examples of the documentation.")
    ap.add_argument("files", nargs="+", metavar="FILE.md")
    ap.add_argument("--gradcomp", default=str(ROOT / "build/release/experiments/gradcomp"),
                    help="the gradcomp binary (default: build/release/experiments/gradcomp)")
    ap.add_argument("--list", action="store_true", help="list the examples and what would be done, run nothing")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directories")
    a = ap.parse_args(argv)
    try:
        if a.list:
            for f in a.files:
                for ex in examples_of(f):
                    what = "skip: " + ex.skip if ex.skip else ("run" if ex.runnable else "not an example")
                    print(f"{ex.label()}: {what}: {ex.steps[0][0] if ex.steps else ''}")
            return 0
        if not Path(a.gradcomp).is_file():
            raise Usage(f"{a.gradcomp}: no gradcomp binary (build it, or give --gradcomp)")
        failed = passed = skipped = 0
        for f in a.files:
            for ex, status, detail in run_file(f, a.gradcomp, a.keep):
                took = f" [{ex.seconds:.1f} s]" if status != "skip" else ""
                print(f"{status:4} {ex.label()}{took}: {ex.steps[0][0]}" + (f"  ({detail})" if status == "skip" else ""))
                if status == "FAIL":
                    failed += 1
                    print(detail)
                elif status == "ok":
                    passed += 1
                else:
                    skipped += 1
        print(f"doc examples: {passed} passed, {failed} failed, {skipped} skipped")
        return 1 if failed else 0
    except Usage as e:
        print(f"doc_examples: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"doc_examples: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
