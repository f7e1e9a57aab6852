#!/usr/bin/env python3
"""Convert an RGB EXR (e.g. a float32 Mitsuba reference) to a compact half-float EXR with lossless ZIP
compression, and print what the conversion cost: the worst relative rounding over all pixel-channels
and the change of each channel's image mean.

    python assets/cornell/exr_to_half.py IN.exr OUT.exr

Runs in the Mitsuba peer's venv (numpy, OpenEXR), which make_reference.sh activates.
"""
import os
import sys

import numpy as np
import OpenEXR

sys.path.insert(0, os.environ.get("MITSUBA_PEER", os.path.join(os.path.dirname(__file__), "../../../shared/peers/mitsuba")))
import metrics  # noqa: E402  (the peer's EXR reader)


def main():
    if len(sys.argv) != 3:
        raise SystemExit("usage: exr_to_half.py IN.exr OUT.exr")
    src, dst = sys.argv[1:]
    img = metrics.read_exr(src).astype(np.float32)
    half = img.astype(np.float16)
    if not np.isfinite(half).all():
        raise SystemExit(f"{src}: a value does not fit a half float")
    x, y = img.astype(np.float64), half.astype(np.float64)
    nz = x != 0
    worst = float((np.abs(x - y)[nz] / np.abs(x[nz])).max()) if nz.any() else 0.0
    change = y.reshape(-1, 3).sum(0) / x.reshape(-1, 3).sum(0) - 1.0
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": half}) as f:
        f.write(dst)
    h, w = img.shape[:2]
    print(f"{src} -> {dst}: {w}x{h} half float, ZIP, {os.path.getsize(dst)} bytes; worst relative rounding "
          f"{worst:.3e}; image mean change {change[0]:+.2e} {change[1]:+.2e} {change[2]:+.2e} (relative)")


if __name__ == "__main__":
    main()
