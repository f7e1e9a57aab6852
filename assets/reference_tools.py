"""Helpers shared by the reference tooling of the scene suites (../stability, ../specular): finding the
Mitsuba peer, reading a reference (mean, variance of the mean, metadata) and checking the one
converter warning our Lambertian materials cause.

Imported by <suite>/summarize_refs.py and stability/render_ref_exact_shadow.py with this folder on
sys.path. Standard library only at import; `load` needs numpy and the peer's metrics.py (run it in the
Mitsuba venv).
"""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

# The converter ignores KHR_materials_specular; with specularFactor 0 (no dielectric specular layer)
# its `diffuse` is exactly the material, so this warning is allowed where it names those materials.
SPECULAR_WARNING = "KHR_materials_specular is not modelled and was ignored"


def peer_dir(needed, who):
    """The Mitsuba peer folder ($MITSUBA_PEER, ../../shared/peers/mitsuba, /work/shared/...), recognised
    by the file `needed`; exits naming `who` when it is missing."""
    for d in (os.environ.get("MITSUBA_PEER"), os.path.join(HERE, "..", "..", "shared", "peers", "mitsuba"),
              "/work/shared/peers/mitsuba"):
        if d and os.path.exists(os.path.join(d, needed)):
            return os.path.abspath(d)
    sys.exit("%s: cannot find the Mitsuba peer scripts (set MITSUBA_PEER)" % who)


def peer_metrics(who):
    """The peer's metrics.py (EXR reader), imported from the peer folder."""
    sys.path.insert(0, peer_dir("metrics.py", who))
    import metrics  # noqa: E402

    return metrics


def load(suite_dir, rec, metrics):
    """(mean, variance of the mean, metadata) of a manifest entry's reference, as float64 arrays."""
    import numpy as np

    img = metrics.read_exr(os.path.join(suite_dir, rec["reference"])).astype(np.float64)
    var = metrics.read_exr(os.path.join(suite_dir, rec["reference_var"])).astype(np.float64)
    with open(os.path.join(suite_dir, rec["reference_meta"])) as fh:
        meta = json.load(fh)
    return img, var, meta


def check_specular_warning(suite_dir, rec, w):
    """The KHR_materials_specular warning may name only materials with specularFactor 0 (the
    Lambertian ones: no specular layer, exactly Mitsuba's `diffuse`), and must name all of them.
    Returns the problem, or None. References rendered before the scenes carried the extension have no
    such warning."""
    with open(os.path.join(suite_dir, rec["file"])) as fh:
        mats = json.load(fh)["materials"]
    want = ["material %d '%s'" % (i, m["name"]) for i, m in enumerate(mats)
            if m.get("extensions", {}).get("KHR_materials_specular") == {"specularFactor": 0.0}]
    listed = w[len(SPECULAR_WARNING):].strip()
    if listed != "[%s]" % ", ".join(want):
        return "the KHR_materials_specular warning names %s, not the specularFactor-0 materials [%s]" % (
            listed, ", ".join(want))
    return None


def fmt3(v, f="%.6g"):
    return ", ".join(f % x for x in v)
