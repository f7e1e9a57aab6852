#!/usr/bin/env python3
"""The Mitsuba peer's render_ref.py with another sampler than its `independent` one:

    python assets/bench/mitsuba_sampler.py SAMPLER SCENE.gltf [render_ref.py args...]

SAMPLER is a Mitsuba 3 sampler plugin (independent, stratified, multijitter, orthogonal, ldsampler);
everything else is render_ref.py's (same conversion, passes, timing and RESULT line). For measuring
ashlight's Sobol' sampler against Mitsuba's own stratified samplers (assets/bench/side_by_side.py
--mitsuba-sampler); reference data only, as the peer itself.
"""
import os
import sys

PEER = os.environ.get("MITSUBA_PEER", os.path.join(os.path.dirname(__file__), "../../../shared/peers/mitsuba"))
sys.path.insert(0, PEER)
import gltf2mitsuba as g2m  # noqa: E402
import render_ref  # noqa: E402


def main():
    sampler, argv = sys.argv[1], sys.argv[2:]
    convert = g2m.convert

    def convert_with_sampler(*args, **kw):
        conv = convert(*args, **kw)
        to_dict = conv.mitsuba_dict

        def patched():
            d = to_dict()
            d["sensor"]["sampler"]["type"] = sampler
            return d

        conv.mitsuba_dict = patched
        return conv

    g2m.convert = convert_with_sampler
    return render_ref.main(argv)


if __name__ == "__main__":
    sys.exit(main())
