#!/usr/bin/env python3
"""ashlight and Mitsuba 3 side by side on one scene, alternating runs on the same machine.

    . ~/.cache/mitsuba-peer/venv/bin/activate        # the peer: ../shared/peers/mitsuba/setup.sh
    python assets/bench/side_by_side.py SCENE.gltf --spp 64 --res 256x256 --rounds 3 \
        [--ref REF.exr] [--ashlight BINARY]... [--icd ICD.json]... [-- EXTRA ashlight ARGS]

Per round: one `ashlight render` of each binary (default target/release/ashlight) on each Vulkan driver given (--icd: a VK_ICD_FILENAMES value; default
the system's), then one Mitsuba `llvm_ad_rgb` render through the peer's render_ref.py (same scene, spp,
depth, seed 0, 1) per --mitsuba-sampler (default: the peer's independent sampler). Prints the median render time of each (ashlight: the GPU time of its dispatches;
Mitsuba: its render time without scene loading), Msamples/s, the image means (they must agree within
noise) and, with --ref, relMSE against the reference. Shared machines are noisy: read medians and
ratios of runs made together, as here.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

import numpy as np

PEER = os.environ.get("MITSUBA_PEER", os.path.join(os.path.dirname(__file__), "../../../shared/peers/mitsuba"))
sys.path.insert(0, PEER)
import metrics  # noqa: E402  (the peer's relMSE and EXR reader)


def ashlight_run(binary, scene, res, spp, seed, out, icd, extra):
    env = dict(os.environ)
    if icd:
        env["VK_ICD_FILENAMES"] = icd
    cmd = [binary, "render", scene, "--res", res, "--spp", str(spp), "--seed", str(seed), "-o", out] + extra
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    m = re.search(r"in ([\d.]+) s \(GPU ([\d.]+) s\)", p.stdout)
    return float(m.group(2)), float(m.group(1))


def mitsuba_run(scene, res, spp, seed, out, sampler="independent"):
    script = [os.path.join(PEER, "render_ref.py")] if sampler == "independent" else \
        [os.path.join(os.path.dirname(__file__), "mitsuba_sampler.py"), sampler]
    cmd = [sys.executable] + script + [scene, "--res", res, "--spp", str(spp),
                                       "--seed", str(seed), "--out", out, "--no-png"]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    r = json.loads(p.stdout.strip().splitlines()[-1].split("RESULT ", 1)[1])
    return r["render_s"], r["wall_s"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--res", default="256x256")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--ref")
    ap.add_argument("--ashlight", action="append", default=[], help="binaries to compare (repeatable)")
    ap.add_argument("--icd", action="append", default=[])
    ap.add_argument("--mitsuba-sampler", action="append", default=[],
                    help="Mitsuba sampler plugins to run (repeatable; default independent, the peer's)")
    ap.add_argument("extra", nargs="*")
    a = ap.parse_args()
    icds = a.icd or [""]
    binaries = a.ashlight or ["target/release/ashlight"]
    w, h = map(int, a.res.split("x"))
    samples = w * h * a.spp
    tmp = tempfile.mkdtemp(prefix="side_by_side_")
    rows = {}
    ref = metrics.read_exr(a.ref) if a.ref else None
    for r in range(a.rounds):
        for bi, binary in enumerate(binaries):
            for ii, icd in enumerate(icds):
                out = os.path.join(tmp, f"ash_{bi}_{ii}_{r}.exr")  # (one file per binary, driver and round)
                gpu, _wall = ashlight_run(binary, a.scene, a.res, a.spp, r + 1, out, icd, a.extra)
                driver = os.path.basename(icd) if icd else "system driver"
                rows.setdefault(f"{os.path.basename(binary)} ({driver})", []).append((gpu, out))
        for sampler in a.mitsuba_sampler or ["independent"]:
            out = os.path.join(tmp, f"mi_{sampler}_{r}.exr")
            render_s, _ = mitsuba_run(a.scene, a.res, a.spp, r + 1, out, sampler)
            rows.setdefault(f"Mitsuba 3 llvm_ad_rgb ({sampler})", []).append((render_s, out))
    print(f"{a.scene} {a.res} {a.spp} spp, {a.rounds} alternating rounds")
    base = None
    for name, runs in rows.items():
        # (relMSE is reported per round, in round order)
        t = statistics.median(x for x, _ in runs)
        imgs = [metrics.read_exr(p) for _, p in runs]
        mean = np.mean([im.reshape(-1, 3).mean(0) for im in imgs], axis=0)
        rel = [metrics.relmse(im, ref) for im in imgs] if ref is not None else []
        base = base or t
        print(f"  {name:<40} median {t:7.3f} s ({', '.join(f'{x:.3f}' for x, _ in runs)}), "
              f"{samples / t / 1e6:6.2f} Msamples/s, mean RGB {mean[0]:.5f} {mean[1]:.5f} {mean[2]:.5f}"
              + (f", relMSE {', '.join(f'{x:.5f}' for x in rel)}" if rel else ""))


if __name__ == "__main__":
    main()
