#!/usr/bin/env python3
"""Runs the command and recipe blocks of README.md and docs/*.md as written.

Every fenced ```sh or ```json block must be preceded (on the line before the fence) by
one of
    <!-- doc-test: run -->                 run it (sh: as one bash script; json: `kappa run`)
    <!-- doc-test: run, needs DATA -->     the same, skipped visibly when DATA (a path
                                           relative to the project root) is absent
    <!-- doc-test: skip: REASON -->        not run, with the reason (a synopsis, a cluster)
so a new block cannot go untested silently. Each block runs in a fresh folder holding a
copy of docs/ (so `kappa run docs/recipes/X.json` works and writes nothing into the
clone), with the build's bin/ first on PATH and ../shared beside it when the clone has
it. Usage: doc_blocks.py SOURCE_DIR BIN_DIR
"""
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

MARK = re.compile(r"<!--\s*doc-test:\s*(run(?:,\s*needs\s+(\S+))?|skip:\s*(.+?))\s*-->")


def blocks(path):
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        fence = re.match(r"^```(\w*)\s*$", lines[i])
        if not fence:
            i += 1
            continue
        lang, start = fence.group(1), i + 1
        j = start
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        marker = MARK.search(lines[i - 1]) if i > 0 else None
        yield lang, i + 1, "\n".join(lines[start:j]) + "\n", marker
        i = j + 1


def main():
    source, bin_dir = pathlib.Path(sys.argv[1]).resolve(), pathlib.Path(sys.argv[2]).resolve()
    shared = source.parent / "shared"
    files = [source / "README.md"] + sorted((source / "docs").glob("*.md"))
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    failures, ran, skipped = [], 0, []
    for f in files:
        for lang, line, text, marker in blocks(f):
            if lang not in ("sh", "json"):
                continue
            where = f"{f.relative_to(source)}:{line}"
            if marker is None:
                failures.append(f"{where}: a ```{lang} block without a <!-- doc-test: ... --> marker")
                continue
            if marker.group(3):
                skipped.append(f"{where}: {marker.group(3)}")
                continue
            need = marker.group(2)
            if need and not (source / need).exists():
                skipped.append(f"{where}: needs {need}, which is absent (SKIPPED)")
                continue
            with tempfile.TemporaryDirectory(prefix="kappa-doc-") as tmp:
                work = pathlib.Path(tmp) / "kappa"
                shutil.copytree(source / "docs", work / "docs")
                if shared.is_dir():
                    os.symlink(shared, pathlib.Path(tmp) / "shared")
                if lang == "json":
                    (work / "recipe.json").write_text(text)
                    cmd = ["kappa", "run", "--quiet", "recipe.json"]
                else:
                    cmd = ["bash", "-euo", "pipefail", "-c", text]
                r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=600)
                ran += 1
                status = "ok" if r.returncode == 0 else f"FAILED (exit {r.returncode})"
                print(f"{where}: {status}")
                if r.returncode != 0:
                    failures.append(f"{where}: exit {r.returncode}\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    for s in skipped:
        print(f"{s} [not run]")
    print(f"{ran} blocks ran, {len(skipped)} not run, {len(failures)} failed")
    for f in failures:
        print("FAIL " + f, file=sys.stderr)
    return 1 if failures or ran == 0 else 0


if __name__ == "__main__":
    sys.exit(main())
