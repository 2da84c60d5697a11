"""The tenth held-out group: three **synthetic** volumes of branching tubular trees, from the
third generator (:mod:`benchmarks.vessel_phantom`), built differently from the two earlier ones.

The registries were searched for a real labelled volume no earlier group used (docs/grow.md,
"Held-out cases, tenth group", lists what was searched); none was found, so this group is
synthetic, as the brief allows: seeded, drawn from the recipe written in
:mod:`benchmarks.vessel_phantom`'s docstring before any method ran on it.

Cases (:data:`LOADERS`; every one under ``--rw-max-voxels``, so every peer runs):

* ``synthetic vessel trees CT`` — an organ with three labelled trees (two bright, one dark
  duct-like under the parenchyma) and one unlabelled bright tree; Gaussian noise; 0.8×0.8×1.5 mm.
* ``synthetic vessel trees MR`` — four trees, two bright and two dark (flow voids), a strong
  bias field and Rician noise; 1 mm.
* ``synthetic neurites`` — four neurons (a soma and three dimming dendrite trees each) and one
  unlabelled neuron in a dark field, an anisotropic point-spread function and photon noise;
  voxel units.

    python3 -m benchmarks.tenth_scans          # the cases: shapes, labels, recipe
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from benchmarks.scan_loaders import RealCase, left_out_note  # noqa: E402
from benchmarks.vessel_phantom import CASES, MIN_VOXELS, make_trees  # noqa: E402


def _provenance(name, setting, truth, info) -> str:
    kept = int(truth.max())
    return (f"SYNTHETIC (benchmarks/vessel_phantom.py, the third generator: branching tubular "
            f"trees; seed {setting.seed}): {setting.note}; "
            f"{'×'.join(map(str, setting.shape))} voxels of "
            f"{' × '.join(f'{v:g}' for v in setting.spacing)}"
            f"{' (voxel units)' if setting.host == 'field' else ' mm'}, "
            f"{setting.trees} labelled trees ({kept} kept), {setting.distractors} unlabelled, "
            f"{setting.noise_kind} noise {setting.noise:g}, bias ±{setting.bias:g}"
            + left_out_note(info["left_out"], MIN_VOXELS, kept_off=True))


def _loader(name):
    def load_case():
        setting = CASES[name]
        image, truth, spacing, occupied, info = make_trees(setting)
        return RealCase(name, image, truth, spacing, occupied,
                        _provenance(name, setting, truth, info))
    load_case.__name__ = load_case.__qualname__ = f"tenth_scans case {name!r}"
    return load_case


LOADERS = {name: _loader(name) for name in CASES}


def main(argv=None) -> int:
    """Print each case: shape, spacing, object count and sizes, provenance (no grow)."""
    for name, load_case in LOADERS.items():
        case = load_case()
        ids, counts = np.unique(case.truth[case.truth > 0], return_counts=True)
        print(f"{name}: {case.image.shape} at {case.spacing}, {ids.size} objects of "
              f"{counts.min()}-{counts.max()} voxels\n    {case.provenance}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
