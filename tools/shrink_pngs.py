"""Re-encode figures as 256-colour palette PNGs (line plots lose nothing visible; 3-5x smaller).

    python tools/shrink_pngs.py docs/results

Keeps docs/results under its 5 MB budget. A file is rewritten only when the palette version is
smaller.
"""
from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image


def shrink(path: Path) -> tuple[int, int]:
    before = path.stat().st_size
    img = Image.open(path).convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    tmp = path.with_suffix(".tmp.png")
    img.save(tmp, optimize=True)
    after = tmp.stat().st_size
    if after < before:
        tmp.replace(path)
    else:
        tmp.unlink()
        after = before
    return before, after


if __name__ == "__main__":
    total = [0, 0]
    for root in sys.argv[1:] or ["docs/results"]:
        for png in sorted(Path(root).rglob("*.png")):
            b, a = shrink(png)
            total[0] += b
            total[1] += a
    print(f"{total[0] / 1e6:.2f} MB -> {total[1] / 1e6:.2f} MB")
