#!/usr/bin/env python3
"""render_ref.py with shadow rays that reach (almost) all the way to the light.

Why: Mitsuba 3's `path` integrator tests next-event visibility with
SurfaceInteraction.spawn_ray_to(), whose ray stops at dist * (1 - ShadowEpsilon), ShadowEpsilon =
1500 * 10 * 2^-24 = 8.9e-4 (mitsuba/core/math.h, render/interaction.h). Any occluder closer to the
light than 8.9e-4 * dist is missed. In occluded_light.gltf the occluder lies 1e-3 below the light,
so every shading point more than ~1.12 below the light (the floor, the lower walls, the small box)
sees the light straight through it: Mitsuba's `path` renders that scene about 1700x too bright
(image mean 0.0529 against 3.19e-5, red).

This script registers `path_exact_shadow`, a copy of Mitsuba's `path` integrator (unidirectional,
NEE + BSDF sampling combined by the power heuristic, Russian roulette from rr_depth with
q = min(max(throughput) * eta^2, 0.95)) whose only change is the shadow ray: it starts where
spawn_ray_to starts it (the offset origin) and ends at dist * (1 - 1e-5), about 100x closer to
the light (still ~40 float32 ulps of dist short of it, so the light itself is never hit). Then it
runs render_ref.py unchanged with that integrator. Everything else (conversion, passes, --moments,
the .json record) is render_ref.py's; the .json gets "integrator": "path_exact_shadow".

Usage: the same arguments as render_ref.py, e.g.
    python render_ref_exact_shadow.py occluded_light.gltf --res 64x64 --spp 16384 --moments \
        --out refs/occluded_light.exr
The peer scripts are found through $MITSUBA_PEER, else ../../../shared/peers/mitsuba (from this
folder), else /work/shared/peers/mitsuba.
"""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SHADOW_REL_EPS = 1e-5

sys.path.insert(0, os.path.join(HERE, ".."))
sys.dont_write_bytecode = True  # no __pycache__ in assets/
import reference_tools as rt  # noqa: E402

dr = mi = None  # imported by register(), as module globals: @dr.syntax resolves names there


def mis_weight(pdf_a, pdf_b):
    """Power heuristic, as mitsuba/python/ad/integrators/common.py."""
    a2 = dr.square(pdf_a)
    b2 = dr.square(pdf_b)
    w = a2 / (a2 + b2)
    return dr.detach(dr.select(dr.isfinite(w), w, 0))


def register():
    """Define and register the integrator (after mi.set_variant)."""
    global dr, mi
    import drjit as dr
    import mitsuba as mi

    class PathExactShadow(mi.SamplingIntegrator):
        def __init__(self, props):
            super().__init__(props)
            self.max_depth = props.get("max_depth", 8)
            self.rr_depth = props.get("rr_depth", 5)
            self.hide_emitters = props.get("hide_emitters", False)
            self.shadow_rel_eps = props.get("shadow_rel_eps", SHADOW_REL_EPS)
            if self.hide_emitters:
                raise ValueError("path_exact_shadow: hide_emitters is not supported")

        @dr.syntax
        def sample(self, scene, sampler, ray, medium=None, active=True):
            bsdf_ctx = mi.BSDFContext()
            ray = mi.Ray3f(ray)
            depth = mi.UInt32(0)
            L = mi.Spectrum(0)
            beta = mi.Spectrum(1)
            eta = mi.Float(1)
            active = mi.Bool(active)
            prev_si = dr.zeros(mi.SurfaceInteraction3f)
            prev_bsdf_pdf = mi.Float(1.0)
            prev_bsdf_delta = mi.Bool(True)
            max_depth = mi.UInt32(self.max_depth if self.max_depth >= 0 else 0xFFFFFFFF)

            while dr.hint(active, label="path_exact_shadow"):
                si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=(depth == 0), active=active)

                # Emission found by the previous BSDF sample (or the camera ray), MIS-weighted.
                ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
                em_pdf = scene.pdf_emitter_direction(prev_si, ds, active & ~prev_bsdf_delta)
                mis_bsdf = mis_weight(prev_bsdf_pdf, em_pdf)
                L += beta * mis_bsdf * ds.emitter.eval(si, active)

                active_next = active & (depth + 1 < max_depth) & si.is_valid()
                bsdf = si.bsdf(ray)

                # Next-event estimation with the long shadow ray.
                active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
                ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), False, active_em)
                active_em &= ds.pdf != 0.0
                ray_em = si.spawn_ray_to(ds.p)
                dist = dr.norm(ds.p - ray_em.o)
                ray_em.maxt = dist * (1.0 - self.shadow_rel_eps)
                active_em &= ~scene.ray_test(ray_em, active_em)
                wo = si.to_local(ds.d)
                bsdf_val, bsdf_pdf = bsdf.eval_pdf(bsdf_ctx, si, wo, active_em)
                mis_em = dr.select(ds.delta, 1.0, mis_weight(ds.pdf, bsdf_pdf))
                L += dr.select(active_em, beta * mis_em * bsdf_val * em_weight, 0.0)

                # BSDF sampling.
                bs, bsdf_weight = bsdf.sample(bsdf_ctx, si, sampler.next_1d(), sampler.next_2d(), active_next)
                ray = si.spawn_ray(si.to_world(bs.wo))
                eta *= bs.eta
                beta *= bsdf_weight
                prev_si = dr.detach(si, True)
                prev_bsdf_pdf = bs.pdf
                prev_bsdf_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)

                # Stopping criterion, in the order of Mitsuba's path.cpp.
                depth[si.is_valid()] += 1
                beta_max = dr.max(mi.unpolarized_spectrum(beta))
                rr_prob = dr.minimum(beta_max * dr.square(eta), 0.95)
                rr_active = depth >= self.rr_depth
                beta[rr_active] *= dr.rcp(rr_prob)
                rr_continue = sampler.next_1d() < rr_prob
                active = active_next & (~rr_active | rr_continue) & (beta_max != 0.0)

            return L, depth != 0, []

        def aov_names(self):
            return []

        def to_string(self):
            return f"PathExactShadow[max_depth={self.max_depth}, rr_depth={self.rr_depth}, " \
                   f"shadow_rel_eps={self.shadow_rel_eps}]"

    mi.register_integrator("path_exact_shadow", lambda props: PathExactShadow(props))


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    sys.path.insert(0, rt.peer_dir("render_ref.py", "render_ref_exact_shadow"))
    import gltf2mitsuba as g2m
    import render_ref

    orig = g2m.Conversion.mitsuba_dict
    state = {"registered": False}

    def mitsuba_dict(self):
        if not state["registered"]:
            register()
            state["registered"] = True
        d = orig(self)
        d["integrator"] = {**d["integrator"], "type": "path_exact_shadow"}
        d["integrator"].pop("hide_emitters", None)
        return d

    g2m.Conversion.mitsuba_dict = mitsuba_dict
    rc = render_ref.main(argv)
    if rc == 0:
        out = "ref.exr"
        for i, a in enumerate(argv):
            if a == "--out":
                out = argv[i + 1]
            elif a.startswith("--out="):
                out = a.split("=", 1)[1]
        meta = os.path.splitext(out)[0] + ".json"
        with open(meta) as fh:
            rec = json.load(fh)
        rec["integrator"] = "path_exact_shadow"
        rec["shadow_rel_eps"] = SHADOW_REL_EPS
        with open(meta, "w") as fh:
            json.dump(rec, fh, indent=1)
    return rc


if __name__ == "__main__":
    sys.exit(main())
