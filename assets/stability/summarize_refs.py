#!/usr/bin/env python3
"""Summarise and sanity-check the stability references in refs/ (run by make_references.sh).

For every scene of manifest.json: checks that refs/<scene>.json was rendered with the manifest's
options, and prints spp, render/wall time, the image mean RGB and its standard error
sqrt(sum var) / npixels (var from <scene>_var.exr, the variance of each pixel's mean).
Then the sanity checks, with the peer's metrics.py:
  * scenes with compare_to = cornell_unit: image-mean difference in standard errors of the
    difference, and the 4x4-block z-test (both variances);
  * tiny_light: its hot pixels (the light seen directly) and the image mean without them;
  * grazing_plane: against the analytic image.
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


def mean_se(img, var, mask=None):
    if mask is None:
        mask = np.ones(img.shape[:2], bool)
    n = mask.sum()
    return img[mask].mean(0), np.sqrt(var[mask].sum(0)) / n


def check_meta(name, rec, meta):
    o = meta["options"]
    m = rec["mitsuba"]
    problems = []
    want = {"spp": m["spp"], "seed": m["seed"], "max_depth": 8, "rr_depth": 5, "moments": True,
            "variant": m["variant"], "res": "%dx%d" % tuple(rec["resolution"])}
    bg = rec["mitsuba"]["args"][rec["mitsuba"]["args"].index("--constant-env") + 1] \
        if "--constant-env" in rec["mitsuba"]["args"] else None
    want["constant_env"] = bg
    for k, v in want.items():
        if o.get(k) != v:
            problems.append("%s=%r (manifest: %r)" % (k, o.get(k), v))
    if meta.get("integrator", "path") != m["integrator"]:
        problems.append("integrator %s (manifest: %s)" % (meta.get("integrator", "path"), m["integrator"]))
    for w in meta.get("warnings", []):
        # The only warning allowed: the converter ignoring KHR_materials_specular, naming exactly the
        # specularFactor-0 materials (every material here; make_references.sh allows the same line).
        if not w.startswith(rt.SPECULAR_WARNING):
            problems.append("warning: %s" % w)
        else:
            problems += [p for p in [rt.check_specular_warning(HERE, rec, w)] if p]
    if problems:
        sys.exit("summarize_refs: refs/%s.json does not match manifest.json: %s" % (name, "; ".join(problems)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", help="write the numbers here")
    a = ap.parse_args()
    with open(os.path.join(HERE, "manifest.json")) as fh:
        man = json.load(fh)["scenes"]
    out = {}
    print("| scene | integrator | spp | render s | wall s | mean R, G, B | std. error R, G, B |")
    print("|---|---|---|---|---|---|---|")
    data = {}
    for name, rec in man.items():
        if not os.path.exists(os.path.join(HERE, rec["reference_meta"])):
            print("| %s | (not rendered) | | | | | |" % name)
            continue
        img, var, meta = rt.load(HERE, rec, metrics)
        check_meta(name, rec, meta)
        m, se = mean_se(img, var)
        data[name] = (img, var)
        out[name] = {"spp": meta["spp"], "render_s": meta["render_s"], "wall_s": meta["wall_s"],
                     "integrator": rec["mitsuba"]["integrator"], "mean_rgb": m.tolist(), "se_rgb": se.tolist(),
                     "nonfinite": int((~np.isfinite(img)).sum())}
        print("| %s | %s | %d | %.1f | %.1f | %s | %s |" % (name, rec["mitsuba"]["integrator"], meta["spp"],
              meta["render_s"], meta["wall_s"], rt.fmt3(m), rt.fmt3(se, "%.2g")))

    print()
    if "cornell_unit" in data:
        ui, uv = data["cornell_unit"]
        print("Against cornell_unit (difference of image means in standard errors of the difference; "
              "4x4-block z-test, both variances):")
        for name, rec in man.items():
            if rec["compare_to"] != "cornell_unit" or name not in data:
                continue
            ti, tv = data[name]
            c = metrics.compare(ti.astype(np.float32), ui.astype(np.float32))
            zt, _ = metrics.ztest(ti, ui, tv, uv, block=4)
            zp, _ = metrics.ztest(ti, ui, tv, uv, block=1)
            d = np.array(c["bias_rgb"])
            sed = np.sqrt(tv.reshape(-1, 3).sum(0) + uv.reshape(-1, 3).sum(0)) / (ti.shape[0] * ti.shape[1])
            rel = d / ui.reshape(-1, 3).mean(0)
            out[name]["vs_cornell_unit"] = {"diff_rgb": d.tolist(), "rel_diff_rgb": rel.tolist(),
                                            "diff_over_se": (d / sed).tolist(), "relmse": c["relmse"],
                                            "block4_frac_lt3": zt["z_frac_lt3"],
                                            "pixel_frac_lt3": zp["z_frac_lt3"], "block4_z_mean": zt["z_mean"]}
            print("  %-19s diff %s (rel %s) = %s SE; block-4 |z|<3: %.4f (mean z %+.2f); pixels |z|<3: %.4f; "
                  "relMSE %.2e" % (name, rt.fmt3(d, "%+.2e"), rt.fmt3(rel, "%+.2e"), rt.fmt3(d / sed, "%+.1f"),
                                   zt["z_frac_lt3"], zt["z_mean"], zp["z_frac_lt3"], c["relmse"]))

    if "tiny_light" in data:
        ti, tv = data["tiny_light"]
        mask = np.ones(ti.shape[:2], bool)
        hot = man["tiny_light"]["hot_pixels"]
        print("\ntiny_light hot pixels (the light seen directly; expected direct term from manifest.json):")
        add = np.zeros(3)
        for hp in hot:
            x, y = hp["x"], hp["y"]
            mask[y, x] = False
            add += np.array(hp["direct_emission_rgb"])
            print("  pixel (x=%d, y=%d): reference %s +- %s; expected direct emission alone %s"
                  % (x, y, rt.fmt3(ti[y, x], "%.4g"), rt.fmt3(np.sqrt(tv[y, x]), "%.2g"),
                     rt.fmt3(hp["direct_emission_rgb"], "%.4g")))
        m, se = mean_se(ti, tv, mask)
        npix = ti.shape[0] * ti.shape[1]
        out["tiny_light"]["mean_without_hot_pixels"] = m.tolist()
        out["tiny_light"]["se_without_hot_pixels"] = se.tolist()
        out["tiny_light"]["hot_pixel_direct_term_in_image_mean"] = (add / npix).tolist()
        print("  image mean without them: %s +- %s; the direct term adds %s to the full image mean"
              % (rt.fmt3(m), rt.fmt3(se, "%.2g"), rt.fmt3(add / npix, "%.4g")))

    if "grazing_plane" in data:
        gi, gv = data["grazing_plane"]
        an = man["grazing_plane"]["analytic"]
        H = gi.shape[0]
        rows = np.array([an["sky"]] * an["horizon_row"] + [an["horizon_row_value"]]
                        + [an["plane"]] * (H - an["horizon_row"] - 1))
        ref = np.broadcast_to(rows[:, None, None], gi.shape)
        d = gi - ref
        sd = np.sqrt(gv)
        z = np.where(sd > 0, d / np.where(sd > 0, sd, 1), np.where(d == 0, 0, np.inf))
        m, se = mean_se(gi, gv)
        def region(sl):
            return float(gi[sl].mean()), float(np.sqrt(gv[sl].sum()) / gv[sl].size)
        sky, plane, hor = region(np.s_[:an["horizon_row"]]), region(np.s_[an["horizon_row"] + 1:]), \
            region(np.s_[an["horizon_row"]:an["horizon_row"] + 1])
        out["grazing_plane"]["vs_analytic"] = {"sky_mean": sky, "plane_mean": plane, "horizon_row_mean": hor,
                                               "pixel_frac_lt3": float((np.abs(z) < 3).mean()),
                                               "image_mean_minus_analytic": (m - an["image_mean"]).tolist()}
        print("\ngrazing_plane vs analytic: sky rows %.6f +- %.1g (1), plane rows %.6f +- %.1g (0.5), horizon row "
              "%.6f +- %.1g (%.6f); image mean - analytic = %s (SE %s); pixels |z|<3: %.4f"
              % (sky[0], sky[1], plane[0], plane[1], hor[0], hor[1], an["horizon_row_value"],
                 rt.fmt3(m - an["image_mean"], "%+.2e"), rt.fmt3(se, "%.1e"), (np.abs(z) < 3).mean()))

    if "huge_dim_light" in data:
        hi, hv = data["huge_dim_light"]
        an = man["huge_dim_light"]["analytic_box_top"]
        px = np.array(an["box_top_pixels"])
        vals, vv = hi[px[:, 1], px[:, 0], 0], hv[px[:, 1], px[:, 0], 0]
        m, se = vals.mean(), np.sqrt(vv.sum()) / len(vals)
        z = (vals - an["box_top_radiance"]) / np.sqrt(vv)
        out["huge_dim_light"]["box_top"] = {"mean": float(m), "se": float(se), "analytic": an["box_top_radiance"],
                                            "pixel_frac_lt3": float((np.abs(z) < 3).mean())}
        print("\nhuge_dim_light box top (%d pixels): %.7f +- %.1g, analytic %.7f (%+.1f SE); pixels |z|<3: %.3f"
              % (len(vals), m, se, an["box_top_radiance"], (m - an["box_top_radiance"]) / se, (np.abs(z) < 3).mean()))

    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
