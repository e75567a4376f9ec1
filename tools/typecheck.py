"""mypy on src/pyroswarm against a baseline that may only shrink.

    python tools/typecheck.py            # fails if any file has more type errors than tools/mypy-baseline.txt
    python tools/typecheck.py --update   # writes the current counts as the new baseline

The code base predates the type checker: the baseline records how many errors each file had when it
was adopted, so new code is checked in full and old code can only get better."""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASELINE = ROOT / "tools" / "mypy-baseline.txt"
LINE = re.compile(r"^(src/pyroswarm/[^:]+\.py):\d+: error:")


def current() -> tuple[Counter, str]:
    run = subprocess.run([sys.executable, "-m", "mypy", "src/pyroswarm"], cwd=ROOT, capture_output=True, text=True)
    if run.returncode not in (0, 1):  # 2: mypy itself failed (a syntax error, a bad config)
        sys.exit(f"mypy failed:\n{run.stdout}{run.stderr}")
    return Counter(m.group(1) for m in map(LINE.match, run.stdout.splitlines()) if m), run.stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--update", action="store_true", help="write the current counts as the baseline")
    args = ap.parse_args()
    counts, text = current()
    if args.update:
        BASELINE.write_text("".join(f"{f} {n}\n" for f, n in sorted(counts.items())))
        print(f"baseline: {sum(counts.values())} errors in {len(counts)} files -> {BASELINE.relative_to(ROOT)}")
        return 0
    base = Counter({f: int(n) for f, n in (line.split() for line in BASELINE.read_text().splitlines() if line)})
    worse = {f: (n, base[f]) for f, n in counts.items() if n > base[f]}
    better = sum(max(0, base[f] - counts[f]) for f in base)
    if worse:
        for f, (n, b) in sorted(worse.items()):
            print(f"{f}: {n} type errors, the baseline allows {b}:")
            print("\n".join(line for line in text.splitlines() if line.startswith(f + ":")))
        return 1
    note = f"; {better} fewer than the baseline (python tools/typecheck.py --update)" if better else ""
    print(f"mypy: {sum(counts.values())} errors, none above the baseline{note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
