#!/usr/bin/env python3
"""Summarise and sanity-check the specular references in refs/ (run by make_references.sh).

For every entry of manifest.json: checks that refs/<entry>.json was rendered with the manifest's
options (and with no converter warning beyond the three that README.md explains), and prints spp,
render/wall time, the image mean RGB, its standard error sqrt(sum var) / npixels (var from
<entry>_var.exr, the variance of each pixel's mean), the median per-pixel relative standard error
and the count of non-finite pixels. Then the depth series of cornell_mirror_glass: each max_depth
adds paths, so the image means must increase with the depth (differences in standard errors).
Needs numpy + the peer's EXR reader (run it in the Mitsuba venv). --json OUT writes the numbers.
"""

import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


sys.path.insert(0, os.path.join(HERE, ".."))
sys.dont_write_bytecode = True  # no __pycache__ in assets/
import reference_tools as rt  # noqa: E402

metrics = rt.peer_metrics("summarize_refs")

# The converter warnings README.md explains (see "Material mapping"); anything else is an error.
SPECULAR_WARNING = rt.SPECULAR_WARNING
ALLOWED_WARNING_PREFIXES = (
    "KHR_materials_volume is not modelled and was ignored",
    "metal mapped to Mitsuba conductor (material 'none' x baseColor): Fresnel is the constant baseColor",
    SPECULAR_WARNING,
)


def arg(rec, flag):
    a = rec["mitsuba"]["args"]
    return a[a.index(flag) + 1]


def check_meta(name, rec, meta):
    o = meta["options"]
    m = rec["mitsuba"]
    problems = []
    want = {"spp": m["spp"], "seed": m["seed"], "max_depth": int(arg(rec, "--max-depth")),
            "rr_depth": int(arg(rec, "--rr-depth")), "moments": True, "variant": m["variant"],
            "res": "%dx%d" % tuple(rec["resolution"]), "scene": rec["file"], "constant_env": None}
    for k, v in want.items():
        if o.get(k) != v:
            problems.append("%s=%r (manifest: %r)" % (k, o.get(k), v))
    ash = rec["ashlight_args"]
    if ash[ash.index("--max-depth") + 1] != arg(rec, "--max-depth"):
        problems.append("ashlight --max-depth differs from Mitsuba's")
    if meta.get("integrator", "path") != m["integrator"]:
        problems.append("integrator %s (manifest: %s)" % (meta.get("integrator", "path"), m["integrator"]))
    for w in meta.get("warnings", []):
        if not any(w.startswith(p) for p in ALLOWED_WARNING_PREFIXES):
            problems.append("unexpected warning: %s" % w)
        elif w.startswith(SPECULAR_WARNING):
            problems += [p for p in [rt.check_specular_warning(HERE, rec, w)] if p]
    if problems:
        sys.exit("summarize_refs: refs/%s.json does not match manifest.json: %s" % (name, "; ".join(problems)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", help="write the numbers here")
    a = ap.parse_args()
    with open(os.path.join(HERE, "manifest.json")) as fh:
        man = json.load(fh)["scenes"]
    out, data = {}, {}
    print("| entry | max_depth | spp | render s | wall s | image mean R, G, B | standard error R, G, B "
          "| median pixel rel. SE (G) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rec in man.items():
        if not os.path.exists(os.path.join(HERE, rec["reference_meta"])):
            print("| %s | (not rendered) | | | | | | |" % name)
            continue
        img, var, meta = rt.load(HERE, rec, metrics)
        check_meta(name, rec, meta)
        n = img.shape[0] * img.shape[1]
        m = img.reshape(-1, 3).mean(0)
        se = np.sqrt(var.reshape(-1, 3).sum(0)) / n
        g, gv = img[..., 1], var[..., 1]
        lit = g > 0
        rel = np.median(np.sqrt(gv[lit]) / g[lit]) if lit.any() else float("nan")
        nonfinite = int((~np.isfinite(img)).sum() + (~np.isfinite(var)).sum())
        data[name] = (img, var)
        out[name] = {"max_depth": meta["options"]["max_depth"], "spp": meta["spp"], "render_s": meta["render_s"],
                     "wall_s": meta["wall_s"], "mean_rgb": m.tolist(), "se_rgb": se.tolist(),
                     "median_rel_se_green": float(rel), "black_pixels": int((img.sum(-1) == 0).sum()),
                     "nonfinite": nonfinite, "warnings": meta.get("warnings", [])}
        print("| %s | %d | %d | %.1f | %.1f | %s | %s | %.2f %% |" % (
            name, meta["options"]["max_depth"], meta["spp"], meta["render_s"], meta["wall_s"], rt.fmt3(m),
            rt.fmt3(se, "%.2g"), 100 * rel))
        if nonfinite:
            sys.exit("summarize_refs: %s has %d non-finite values" % (name, nonfinite))

    series = [k for k in ("cornell_mirror_glass_d2", "cornell_mirror_glass_d3", "cornell_mirror_glass_d4",
                          "cornell_mirror_glass") if k in data]
    if len(series) > 1:
        print("\ncornell_mirror_glass by max_depth (image mean, green; each step adds paths, so it must grow):")
        prev = None
        for k in series:
            img, var = data[k]
            n = img.shape[0] * img.shape[1]
            m, se = img[..., 1].mean(), np.sqrt(var[..., 1].sum()) / n
            blk = out[k]["black_pixels"]
            line = "  %-24s depth %d: %.6f +- %.2g, %4d black pixels" % (k, out[k]["max_depth"], m, se, blk)
            if prev is not None:
                d, s = m - prev[0], np.hypot(se, prev[1])
                line += "; +%.6f (%+.0f SE) over the previous depth" % (d, d / s)
                assert d > 3 * s, ("the image mean must grow with max_depth", k)
                # Per pixel: the deeper image is not below the shallower one beyond noise.
                pi, pv = data[prev[2]]
                z = (img - pi) / np.sqrt(np.maximum(var + pv, 1e-30))
                line += "; pixel-channels below the previous depth by > 4 SE: %d" % int((z < -4).sum())
            print(line)
            prev = (m, se, k)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
