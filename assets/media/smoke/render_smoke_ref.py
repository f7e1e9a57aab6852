#!/usr/bin/env python3
"""The Mitsuba 3 volpath reference of cornell_smoke.gltf (run by make_smoke.py --render SPP, in the
Mitsuba venv: ~/.cache/mitsuba-peer/venv; it cannot import pyopenvdb, so make_smoke.py hands over the
density read back from smoke.vdb).

The scene: the peer converter (../shared/peers/mitsuba/gltf2mitsuba.py) for the box, camera and light;
the smoke boundary's BSDF replaced by `null` with a `heterogeneous` interior: sigma_t = scale * a
3-channel `gridvolume` holding density * sigma_t_rgb / max(sigma_t_rgb) (scale = max(sigma_t_rgb),
sigma_t = sigma_a + sigma_s), albedo the constant sigma_s / sigma_t, phase hg g; `volpath`,
max_depth 100, rr_depth 5, box filter, in 16 passes; refs/cornell_smoke.exr (half floats),
refs/cornell_smoke_var.exr (variance of the mean, from the passes) and refs/cornell_smoke.json.

The gridvolume follows the shared convention: its data are the dense array over the VDB's active bbox
[imin, imax] padded by one zero voxel per side (n = imax - imin + 3 per axis), to_world =
N * vdb_xform * translate(imin - 1 - 0.5) * scale(n), filter trilinear, wrap clamp. Mitsuba's cell-centre
convention, checked in its source (src/volumes/grid.cpp, mitsuba3 master; the same in 3.9.1):
eval maps the world point by m_to_local (the inverse of to_world) into the unit cube and looks it up
in a dr::Texture3f of shape (z, y, x, channels) built from data[((z*yres + y)*xres + x)*channels + c];
with FilterMode::Linear the lookup is `p = fmadd(p, res, -0.5); floor(p)` (spelled out in
interpolate_spectral; the drjit texture does the same for the other variants), i.e. element j sits at
cube coordinate (j + 0.5) / n, and clamp wraps to the edge element, which the padding makes 0.
So the array copied from OpenVDB as [i][j][k] is transposed to [k][j][i] for Mitsuba.

Before rendering, the convention is checked independently of this derivation: the density Mitsuba's
own gridvolume evaluates at 4000 random scene points inside the boundary must match openvdb's
BoxSampler rule applied to the VDB's voxels at N^-1 x mapped by the VDB transform (make_smoke.py, with
pyopenvdb's accessor and worldToIndex), to 1e-5. With --constant-check SPP the coefficient side is
checked too: a constant grid filling the boundary against the `homogeneous` medium of the same
coefficients (what the other media references use), image mean and 16x16 blocks within 5 standard
errors; the result goes into the JSON record.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
PEER = os.environ.get("MITSUBA_PEER", os.path.join(ROOT, "..", "shared", "peers", "mitsuba"))
REFS = os.path.join(HERE, "..", "refs")
RES = 64
MAX_DEPTH = 100
PASSES = 16


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", required=True)
    ap.add_argument("--grid-dir", required=True)
    ap.add_argument("--spp", type=int, required=True)
    ap.add_argument("--medium", required=True, help="extras.medium of the smoke material, JSON")
    ap.add_argument("--out", default=os.path.join(REFS, "cornell_smoke"),
                    help="writes OUT.exr, OUT_var.exr, OUT.json (default refs/cornell_smoke)")
    ap.add_argument("--seed", type=int, default=1000, help="pass i uses seed + i (default 1000)")
    ap.add_argument("--constant-check", type=int, default=0, metavar="SPP",
                    help="first compare a constant grid with the homogeneous medium at SPP (see below)")
    a = ap.parse_args()
    medium = json.loads(a.medium)

    sys.path.insert(0, PEER)
    import gltf2mitsuba as g2m  # noqa: E402
    g2m.ensure_llvm_env("llvm_ad_rgb")
    import numpy as np
    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")

    info = json.load(open(os.path.join(a.grid_dir, "grid.json")))
    dense_ijk = np.load(os.path.join(a.grid_dir, "dense_ijk.npy"))
    data_zyx = np.ascontiguousarray(dense_ijk.transpose(2, 1, 0))
    to_world = mi.ScalarTransform4f(info["to_world"])
    sa, ss = np.array(medium["sigma_a"]), np.array(medium["sigma_s"])
    st = sa + ss
    smax = float(st.max())
    sigma_t_grid = {"type": "gridvolume", "grid": mi.VolumeGrid((data_zyx[..., None] * (st / smax)).astype(np.float32)),
                    "to_world": to_world, "filter_type": "trilinear", "wrap_mode": "clamp"}

    # The independent check of the placement: Mitsuba's gridvolume vs BoxSampler on the VDB.
    vol = mi.load_dict(dict(sigma_t_grid))
    pts = np.array(info["probes_world"])
    it = dr.zeros(mi.Interaction3f, len(pts))
    it.p = mi.Point3f(pts[:, 0], pts[:, 1], pts[:, 2])
    got = np.array(vol.eval(it))  # Color3f: (3, points)
    assert got.shape == (3, len(pts)), got.shape
    want = np.array(info["probes_density"])[None, :] * (st / smax)[:, None]
    err = np.abs(got - want).max()
    print(f"convention check: {len(pts)} points ({np.count_nonzero(want[0])} in smoke), max |Mitsuba - BoxSampler| "
          f"= {err:.2e} (density max {want.max():.3f})")
    assert err < 1e-5, err
    # The same with the array left in OpenVDB's [i][j][k] order (no transpose) must fail: the check sees
    # the axes.
    wrong = mi.load_dict(dict(sigma_t_grid, grid=mi.VolumeGrid(
        (np.ascontiguousarray(dense_ijk)[..., None] * (st / smax)).astype(np.float32))))
    werr = np.abs(np.array(wrong.eval(it)) - want).max()
    print(f"  (without the transpose: max error {werr:.2e})")
    assert werr > 100 * err + 1e-3

    ap2 = argparse.ArgumentParser()
    g2m.add_converter_args(ap2)
    opts = ap2.parse_args(["--res", f"{RES}x{RES}", "--max-depth", str(MAX_DEPTH), "--rr-depth", "5"])
    conv = g2m.convert(a.scene, opts)
    d = conv.mitsuba_dict()
    smoke_mat = len(json.load(open(a.scene))["materials"]) - 1
    smoke = [k for k, v in d.items() if isinstance(v, dict) and v.get("type") == "ply"
             and isinstance(v.get("bsdf"), dict) and v["bsdf"].get("id") == f"mat-{smoke_mat}"]
    assert len(smoke) == 1, smoke
    d[smoke[0]]["bsdf"] = {"type": "null"}
    d["integrator"] = {"type": "volpath", "max_depth": MAX_DEPTH, "rr_depth": 5}
    albedo = {"type": "rgb", "value": (ss / st).tolist()}
    phase = {"type": "hg", "g": medium["phase"]["g"]}

    def render(interior, spp, seed):
        """Mean and variance of the mean over PASSES passes, and the seconds."""
        scene = mi.load_dict(dict(d, **{smoke[0]: dict(d[smoke[0]], interior=interior)}))
        acc = np.zeros((RES, RES, 3))
        acc2 = np.zeros((RES, RES, 3))
        t0 = time.perf_counter()
        for i in range(PASSES):
            m = np.asarray(mi.render(scene, spp=spp // PASSES, seed=seed + i), dtype=np.float64)[..., :3]
            acc += m
            acc2 += m * m
            print(f"  pass {i + 1}/{PASSES}: {time.perf_counter() - t0:.1f} s", flush=True)
        mean = acc / PASSES
        return mean, np.maximum(acc2 / PASSES - mean * mean, 0) * PASSES / (PASSES - 1) / PASSES, time.perf_counter() - t0

    constant_check = None
    if a.constant_check:
        # The coefficient side of the mapping (scale x normalised 3-channel sigma_t, constant albedo):
        # a constant gridvolume (density 1 over the whole boundary cube, to_world = N translate(-0.5))
        # against the `homogeneous` medium of the same coefficients, as the other media references use;
        # image mean and each 16x16 block within 5 standard errors.
        n_mat = np.array(info["node_matrix"])
        cube = n_mat @ np.array([[1, 0, 0, -0.5], [0, 1, 0, -0.5], [0, 0, 1, -0.5], [0, 0, 0, 1.0]])
        const = {"type": "heterogeneous", "scale": smax, "albedo": {"type": "constvolume", "value": albedo},
                 "phase": phase,
                 "sigma_t": {"type": "gridvolume", "to_world": mi.ScalarTransform4f(cube.tolist()),
                             "grid": mi.VolumeGrid(np.ones((4, 4, 4, 1), np.float32) * (st / smax).astype(np.float32)),
                             "filter_type": "trilinear", "wrap_mode": "clamp"}}
        homog = {"type": "homogeneous", "scale": smax, "sigma_t": {"type": "rgb", "value": (st / smax).tolist()},
                 "albedo": albedo, "phase": phase}
        (m1, v1, _), (m2, v2, _) = render(const, a.constant_check, 7000), render(homog, a.constant_check, 9000)
        zs = []
        for x0, y0, size in [(0, 0, RES)] + [(16 * bx, 16 * by, 16) for by in range(4) for bx in range(4)]:
            sl = (slice(y0, y0 + size), slice(x0, x0 + size))
            k = size * size
            se = np.hypot(np.sqrt(v1[sl].reshape(-1, 3).sum(0)) / k, np.sqrt(v2[sl].reshape(-1, 3).sum(0)) / k)
            zs.append((m1[sl].reshape(-1, 3).mean(0) - m2[sl].reshape(-1, 3).mean(0)) / se)
        zs = np.array(zs)
        constant_check = {"spp": a.constant_check, "image_mean_heterogeneous": m1.reshape(-1, 3).mean(0).tolist(),
                          "image_mean_homogeneous": m2.reshape(-1, 3).mean(0).tolist(), "image_z": zs[0].tolist(),
                          "max_abs_block_z": float(np.abs(zs[1:]).max())}
        print(f"constant-grid check: {constant_check}")
        assert np.abs(zs).max() < 5.0, zs

    interior = {"type": "heterogeneous", "scale": smax, "sigma_t": sigma_t_grid,
                "albedo": {"type": "constvolume", "value": albedo}, "phase": phase}
    mean, var, secs = render(interior, a.spp, a.seed)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    for file, img in ((a.out + ".exr", mean), (a.out + "_var.exr", var)):
        mi.Bitmap(img.astype(np.float16), mi.Bitmap.PixelFormat.RGB).write(file)
    n = RES * RES
    rec = {"scene": "smoke/cornell_smoke.gltf", "boundary": {"type": "null"}, "res": RES, "spp": a.spp,
           "passes": PASSES, "seed": a.seed, "integrator": "volpath", "max_depth": MAX_DEPTH, "rr_depth": 5,
           "variant": "llvm_ad_rgb", "mitsuba": mi.__version__, "render_s": round(secs, 2),
           "mean_rgb": [float(x) for x in mean.reshape(-1, 3).mean(0)],
           "se_of_mean_rgb": [float(x) for x in np.sqrt(var.reshape(-1, 3).sum(0)) / n],
           "medium": medium, "grid": {"active_bbox": info["bbox"], "to_world": info["to_world"],
                                      "convention_check_max_error": float(err)},
           "constant_grid_check": constant_check,
           "note": "times on the shared 2-core machine, busy"}
    json.dump(rec, open(a.out + ".json", "w"), indent=1)
    print(json.dumps(rec))
    conv.cleanup()


if __name__ == "__main__":
    main()
