"""The report of .ci/latest: the versions that differ from the lock, and each test that moved.

Usage: python .ci/latest_report.py JUNIT.xml LOCK.txt --status N --seconds S --log PYTEST.log
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib.metadata
import re
import xml.etree.ElementTree as ET
from pathlib import Path


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def locked(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==", 1)
            out[_norm(name)] = version.strip()
    return out


def installed() -> dict[str, str]:
    return {_norm(d.metadata["Name"]): d.version for d in importlib.metadata.distributions()}


def numbers(message: str, limit: int = 12) -> list[str]:
    """The lines of a failure that carry its numbers (assert_allclose's mismatch summary, an
    assert's comparison), at most ``limit``."""
    keep = []
    for line in message.splitlines():
        s = line.strip()
        if re.search(r"\d", s) and (
            s.startswith(("E ", "Mismatched", "Max ", "AssertionError", "assert"))
            or "Mismatch" in s
            or " != " in s
            or " == " in s
        ):
            keep.append(s[:200])
        if len(keep) >= limit:
            break
    return keep


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("junit", type=Path)
    ap.add_argument("lock", type=Path)
    ap.add_argument("--status", type=int, required=True)
    ap.add_argument("--seconds", type=int, required=True)
    ap.add_argument("--log", type=Path)
    ap.add_argument("--commit", default="unknown")
    a = ap.parse_args()
    lock, inst = locked(a.lock), installed()
    moved = sorted(
        (name, lock[name], inst[name]) for name in lock if name in inst and inst[name] != lock[name]
    )
    print("# .ci/latest: the suite against the newest releases (not the gate)")
    print()
    print(
        f"Run {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC on commit {a.commit}; "
        f"pytest exit {a.status}, {a.seconds} s."
    )
    print()
    print("## Versions that differ from the lock")
    print()
    print("| package | lock | installed |")
    print("|---|---|---|")
    for name, old, new in moved:
        print(f"| {name} | {old} | {new} |")
    if not moved:
        print("| (none) | | |")
    print()
    failed, counts = [], {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    if a.junit.is_file():
        root = ET.parse(a.junit).getroot()
        for suite in root.iter("testsuite"):
            for k in counts:
                counts[k] += int(suite.get(k, 0))
        for case in root.iter("testcase"):
            for tag in ("failure", "error"):
                node = case.find(tag)
                if node is not None:
                    name = f"{case.get('classname', '')}::{case.get('name', '')}"
                    text = (node.get("message") or "") + "\n" + (node.text or "")
                    failed.append((tag, name, numbers(text)))
    n_pass = counts["tests"] - counts["failures"] - counts["errors"] - counts["skipped"]
    print("## Tests that moved (they pass on the locked versions: `.ci/run` is the gate)")
    print()
    print(
        f"{n_pass} passed, {counts['failures'] + counts['errors']} failed, "
        f"{counts['skipped']} skipped."
    )
    print()
    for tag, name, lines in failed:
        print(f"- **{name}** ({tag})")
        for line in lines:
            print(f"    - `{line}`")
    if not a.junit.is_file():
        print(f"The suite did not finish (pytest exit {a.status}, no results): nothing is known.")
    elif not failed:
        print("None: the newest releases give the locked suite's results.")
    if a.log is not None and a.log.is_file():
        tail = a.log.read_text().splitlines()[-3:]
        print()
        print("pytest's last lines:")
        print()
        print("```")
        print("\n".join(tail))
        print("```")


if __name__ == "__main__":
    main()
