"""Compare two golden manifests (tools/golden_manifest.py): which entries differ, and by how much.

    python tools/golden_compare.py BEFORE.json AFTER.json [--all]

For every entry that differs: the largest relative difference of its numbers (floats are stored
as float.hex), the paths of the values that differ, and the arrays whose hashes differ. A move
that should change nothing shows no entry; a merge that changes numbers shows by how much. The
exit code is 0 when the manifests agree, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def _number(value):
    """The float a manifest leaf stands for, or None."""
    if isinstance(value, str):
        if value in ("nan", "inf", "-inf"):
            return float(value)
        try:
            return float.fromhex(value)
        except ValueError:
            return None
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return None


def _walk(before, after, path, out):
    """Append ``(path, relative difference or None, before, after)`` for every leaf that differs."""
    if isinstance(before, dict) and isinstance(after, dict):
        for key in sorted(set(before) | set(after)):
            if key not in before or key not in after:
                out.append(
                    (f"{path}/{key}", None, before.get(key, "<absent>"), after.get(key, "<absent>"))
                )
            else:
                _walk(before[key], after[key], f"{path}/{key}", out)
        return
    if isinstance(before, list) and isinstance(after, list) and len(before) == len(after):
        for k, (b, a) in enumerate(zip(before, after, strict=True)):
            _walk(b, a, f"{path}[{k}]", out)
        return
    if before == after:
        return
    x, y = _number(before), _number(after)
    if x is not None and y is not None:
        if math.isnan(x) and math.isnan(y):
            return
        scale = max(abs(x), abs(y))
        relative = abs(x - y) / scale if scale and math.isfinite(scale) else math.inf
        out.append((path, relative, x, y))
    else:
        out.append((path, None, before, after))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--all", action="store_true", help="every differing value, not 5")
    args = parser.parse_args(argv)
    with open(args.before) as stream:
        before = json.load(stream)
    with open(args.after) as stream:
        after = json.load(stream)
    differing = 0
    for name in sorted(set(before) | set(after)):
        if name not in before or name not in after:
            print(f"{name}: only in {'after' if name in after else 'before'}")
            differing += 1
            continue
        found: list = []
        _walk(before[name], after[name], "", found)
        if not found:
            continue
        differing += 1
        numbers = [r for _, r, _, _ in found if r is not None]
        largest = f"largest relative difference {max(numbers):.2e}" if numbers else "no number"
        print(f"{name}: {len(found)} values differ; {largest}")
        shown = found if args.all else sorted(found, key=lambda f: -(f[1] or math.inf))[:5]
        for path, relative, x, y in shown:
            what = f"{relative:.2e}" if relative is not None else "differs"
            print(f"    {path}: {what}  ({str(x)[:60]} -> {str(y)[:60]})")
    print(f"{differing} of {len(set(before) | set(after))} entries differ")
    return 0 if differing == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
