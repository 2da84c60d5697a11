"""``SegmentParams``: every knob of the pipeline in one dataclass with a strict JSON round trip.

The defaults are the ones the quality benchmark (``benchmarks/segment_quality.py``) picked; the
evidence is in ``docs/segmentation.md``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, fields

from .errors import SegmentationError

_CHOICES = {
    "equalize": ("none", "global", "adaptive"),
    "lowpass": ("none", "gaussian", "median"),
    "centres": ("select", "weighted_kmeans", "ward", "even", "even_mid"),
    "fisher": ("off", "sum_sq", "sum"),
    "fisher_scope": ("all", "ambiguous"),
    "fisher_targets": ("nearest", "all"),
    "background": ("darkest", "largest", "none"),
    "tail_swap": ("least_useful", "darkest"),
    "bias_method": ("sharpen", "clusters"),
    "modality": ("auto", "ct", "mr", "microscopy", "photo", "generic"),
}
# Fields whose None means "the detected modality's default" (segmentation.modality); each
# resolves to one of these
_BY_MODALITY = {
    "spatial_prior": ("vote", "mrf"),
    "centre_init": ("som", "hu"),
    "inner_background": (False, True),
    "necks": (False, True),
}

# Integer fields: (least, most).  The upper bounds are sanity limits far above any setting the
# quality benchmark uses (map 14×14, 2·10⁵ updates, 10 k-means rounds): past them a typo
# (som_rows = 100000, som_steps = 1e12) would exhaust memory or run for days.
_INT_RANGES = {"seed": (0, 2**63 - 1),
               "som_rows": (1, 256), "som_cols": (1, 256),
               "som_steps": (1, 10**7), "som_refine_steps": (0, 10**7),
               "kmeans_rounds": (0, 1000), "fisher_sweeps": (0, 1000), "edge_gap": (0, 100),
               "edge_min_length": (1, 10**6), "vote_iterations": (0, 1000), "vote_min": (0, 26),
               "split_min_voxels": (1, 2**62), "median_size": (1, 15), "auto_k_max": (2, 255),
               "tail_protect": (0, 26), "bias_degree": (0, 8), "bias_iterations": (1, 100),
               "mrf_iterations": (1, 100)}


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass
class SegmentParams:
    """Parameters of :func:`segmentation.segment` (phase numbers follow the paper's Fig. 5).

    Attributes
    ----------
    seed : int
        Seeds the SOM sample and any other random choice: same input + params → same labels.
    clip_percentiles : (float, float)
        Intensities are clipped to these percentiles before scaling to [-1, 1] (0, 100 = the
        paper's min/max; the default ignores a few outliers such as metal).
    equalize : {"none", "global", "adaptive"}
        1.1 histogram equalisation (global, or CLAHE with ``clahe_clip``).
    lowpass : {"none", "gaussian", "median"}
        1.1 low-pass filter; ``lowpass_sigma`` (Gaussian) or ``median_size``.
    highpass_amount : float
        1.1 high-pass: unsharp masking ``x + amount·(x − gauss(x, highpass_sigma))``; 0 = off.
    som_rows, som_cols : int
        1.2 map size.  ``som_steps`` training samples in stage 1 and ``som_refine_steps`` in
        stage 2 (eq. 1 schedule), drawn at random from the (masked) voxels.
    centres : {"select", "weighted_kmeans", "ward", "even", "even_mid"}
        1.2 how the trained codebook gives k centres: hit-weighted k-means over the nodes with
        hits, Ward clustering of those nodes, or k nodes evenly spaced along the map;
        ``"select"`` (default) keeps whichever of "even" and Ward gives the SOM sample the
        lower Davies–Bouldin index (:func:`segmentation.centres.map_centres`).
    background_first : bool
        1.2 spend exactly one centre on the dominant dark mode (air) and the other k − 1 on the
        rest of the map (see :func:`segmentation.som.codebook_centres`).
    bright_tail : bool
        1.2 give a rare bright mode the trained map did not reach (a lesion) a centre of its own
        (see :func:`segmentation.som.bright_tail_node`); ``tail_swap`` says which of the map's
        k centres it replaces: the darkest foreground one (``"darkest"``, the default: the
        partial-volume ramp between air and tissue; on a real CT the least-useful rule gave up
        the bone-marrow centre and bone Dice fell from 0.63 to 0.09) or the least useful one on
        the SOM sample (``"least_useful"``).  Its centre stays where the mode is
        during the k-means rounds.  ``tail_protect`` > 0: members of that cluster with at least
        this many neighbours (of 8 in 2D, 26 in 3D) in it too are left alone by the vote, so a
        small compact lesion is not eroded; 0 = plain vote.
    bias_degree : int
        1.2 bias-field (shading) correction: 0 = off; otherwise the total degree of a Legendre
        polynomial field (:mod:`segmentation.bias`) fitted on the SOM sample, after which
        every voxel is divided by the field relative to the darkest clip level and the map is
        retrained.  ``bias_method="sharpen"``: label-free, the field that makes the histogram
        of the foreground's log intensities sharpest (N3); ``"clusters"``: the field through
        each voxel's ratio to its cluster centre, ``bias_iterations`` times.
    hit_power : float
        Node weight = hits ** hit_power for the codebook clustering (1 = plain hit weighting;
        smaller values give rare tissue — lesions — more say).
    kmeans_rounds : int
        1.3 "few rounds" of k-means (0 = keep the SOM's centres' assignment).
    busyness_weight : float
        1.3 weight of the diagonal busyness factor (eq. 3) as an extra feature; 0 = off.
    fisher : {"off", "sum_sq", "sum"}
        1.4 Fisher refinement with the variance term read as Σ v_f² (``sum_sq``, eq. 4 as
        printed) or Σ v_f (``sum``); ``fisher_sweeps`` at most, stop when J gains < ``fisher_tol``
        (relative) over a sweep.  ``fisher_min_fraction`` is the guard: no cluster is drained below
        that fraction of its size before refinement.  ``fisher_scope="ambiguous"`` only lets voxels
        whose nearest/second-nearest centre distance ratio exceeds ``fisher_ambiguity`` move.
        ``fisher_targets="nearest"`` lets a voxel move only to the nearest other cluster; with
        ``"all"`` (eq. 4 alone) the Σv² reading moved every lesion voxel of the phantom into
        the air cluster.
    edges : bool
        1.5 protect Sobel edge voxels from the vote.  Thin edges (non-maximum suppression) above
        ``edge_threshold`` × the Otsu threshold of the magnitude; pieces closer than
        ``edge_gap`` voxels are aggregated, and aggregated edges shorter than
        ``edge_min_length`` voxels are dropped.
    vote_iterations : int
        1.6 majority-vote passes (8 neighbours in 2D, 26 in 3D); 0 = off.  ``vote_min`` is the
        least number of neighbour votes needed to change a voxel.  ``vote_gate`` > 0 also asks
        for feature evidence: the voxel must lie within ``vote_gate`` × its own-centre distance
        of the new label's centre (0 = the paper's plain vote).
    epsilon_mm : float or None
        1.6 epsilon split: parts of one cluster farther apart than this (mm between their
        nearest voxel centres) become separate objects, if they hold at least
        ``split_min_fraction`` of the cluster and ``split_min_voxels`` voxels.  None = off.
    split_radius_fraction : float or None
        1.6 epsilon split, relative to the parts' size: two parts join only when their nearest
        voxels are also within this fraction of the smaller part's equivalent radius (the ball
        of its volume, mm) — parts a few voxels apart that are small themselves (nuclei at a
        fine spacing) stay separate objects, while parts of 25 mm radius and more are grouped
        within ``epsilon_mm`` as before.  **Default 0.2** (chosen on the real-scan table's
        tuning cases, docs/segmentation.md); None = ``epsilon_mm`` alone (the rule before).
    background : {"darkest", "largest", "none"}
        Which cluster becomes the anonymous ID 0 (the darkest = air in CT).
    auto_k_max : int
        Largest k the map may propose when ``segment(k=None)``.
    modality : {"auto", "ct", "mr", "microscopy", "photo", "generic"}
        Which kind of image this is (:mod:`segmentation.modality`); "auto" detects it from the
        values, the channels, the dimension and the spacing (``report.modality`` says which
        and why).  The fields below that are None take that modality's default; a value set
        here always wins.
    spatial_prior : {"vote", "mrf"} or None
        1.6 spatial prior: the paper's majority vote (``vote_iterations`` passes), or a Potts
        random field refined by ICM with re-estimated Gaussian clusters (:mod:`segmentation.mrf`,
        ``mrf_beta`` per disagreeing neighbour, ``mrf_iterations`` passes).
    centre_init : {"som", "hu"} or None
        1.2 initial centres: from the self-organising map, or (CT) from tissue Hounsfield
        ranges (air, fat, soft tissue, bone, ... — :data:`segmentation.modality.CT_TISSUES_HU`).
    inner_background : bool or None
        1.6 parts of the background cluster that reach at most one face of the image box (a
        crop's cut plane) and not the mask's edge, and hold ``split_min_voxels`` voxels, become
        a cluster of their own (CT: the lungs and bowel gas, told apart from the air outside
        the body, which reaches several faces).
    necks : bool or None
        1.6 after the epsilon split, every object is cut where it narrows: a watershed of its
        distance transform from the maxima deeper than ``neck_depth_mm`` (so organs of one
        class that touch through a thin neck become separate objects).
    """

    seed: int = 0
    clip_percentiles: tuple = (0.05, 99.95)
    equalize: str = "none"
    clahe_clip: float = 0.01
    lowpass: str = "median"
    lowpass_sigma: float = 0.7
    median_size: int = 3
    highpass_amount: float = 0.0
    highpass_sigma: float = 2.0
    som_rows: int = 8
    som_cols: int = 8
    som_steps: int = 20000
    som_refine_steps: int = 10000
    centres: str = "select"
    hit_power: float = 0.5
    bias_degree: int = 1
    bias_method: str = "sharpen"
    bias_iterations: int = 2
    background_first: bool = True
    bright_tail: bool = True
    tail_protect: int = 6
    tail_swap: str = "darkest"
    kmeans_rounds: int = 5
    busyness_weight: float = 0.0
    fisher: str = "sum_sq"
    fisher_sweeps: int = 2
    fisher_tol: float = 1e-4
    fisher_min_fraction: float = 0.8
    fisher_scope: str = "all"
    fisher_targets: str = "nearest"
    fisher_ambiguity: float = 0.8
    edges: bool = False
    edge_threshold: float = 1.0
    edge_gap: int = 1
    edge_min_length: int = 10
    vote_iterations: int = 2
    vote_min: int = 0
    vote_gate: float = 0.0
    epsilon_mm: float | None = 5.0
    split_radius_fraction: float | None = 0.2
    split_min_fraction: float = 0.005
    split_min_voxels: int = 20
    background: str = "darkest"
    auto_k_max: int = 10
    modality: str = "auto"
    spatial_prior: str | None = None
    mrf_beta: float = 0.6
    mrf_iterations: int = 4
    centre_init: str | None = None
    inner_background: bool | None = None
    necks: bool | None = None
    neck_depth_mm: float = 3.0

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise :class:`SegmentationError` naming the first bad field."""
        for name, choices in _CHOICES.items():
            if getattr(self, name) not in choices:
                raise SegmentationError(f"SegmentParams.{name}={getattr(self, name)!r} is not one "
                                        f"of {', '.join(choices)}")
        cp = self.clip_percentiles
        if (isinstance(cp, (str, bytes)) or not isinstance(cp, (tuple, list)) or len(cp) != 2
                or not all(_is_number(v) and math.isfinite(v) for v in cp)
                or not 0.0 <= float(cp[0]) < float(cp[1]) <= 100.0):
            raise SegmentationError(f"SegmentParams.clip_percentiles={cp!r} must be two "
                                    "percentiles 0 <= low < high <= 100")
        self.clip_percentiles = (float(cp[0]), float(cp[1]))
        for name, (least, most) in _INT_RANGES.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not least <= v <= most:
                raise SegmentationError(f"SegmentParams.{name}={v!r} must be an integer from "
                                        f"{least} to {most}")
        if self.som_rows * self.som_cols < 2:
            raise SegmentationError("SegmentParams.som_rows × som_cols must be at least 2 nodes")
        self._check_memory()
        nonneg = ("clahe_clip", "lowpass_sigma", "highpass_amount", "highpass_sigma",
                  "hit_power", "busyness_weight", "fisher_tol", "fisher_min_fraction",
                  "edge_threshold", "split_min_fraction", "vote_gate", "mrf_beta",
                  "neck_depth_mm")
        for name in nonneg:
            v = getattr(self, name)
            if not _is_number(v) or not 0 <= v < math.inf:
                raise SegmentationError(f"SegmentParams.{name}={v!r} must be a finite number >= 0")
        if not _is_number(self.fisher_ambiguity) or not 0.0 < float(self.fisher_ambiguity) <= 1.0:
            raise SegmentationError(f"SegmentParams.fisher_ambiguity={self.fisher_ambiguity!r} "
                                    "must be in (0, 1]")
        if self.epsilon_mm is not None and not (_is_number(self.epsilon_mm)
                                                and 0 < self.epsilon_mm < math.inf):
            raise SegmentationError(f"SegmentParams.epsilon_mm={self.epsilon_mm!r} must be a "
                                    "positive number of millimetres or null")
        if self.split_radius_fraction is not None and not (
                _is_number(self.split_radius_fraction)
                and 0 < self.split_radius_fraction < math.inf):
            raise SegmentationError(f"SegmentParams.split_radius_fraction="
                                    f"{self.split_radius_fraction!r} must be a positive number "
                                    "or null")
        for name, allowed in _BY_MODALITY.items():
            v = getattr(self, name)
            if v is not None and not any(v is a or (type(v) is type(a) and v == a)
                                         for a in allowed):
                raise SegmentationError(f"SegmentParams.{name}={v!r} must be one of "
                                        f"{', '.join(map(repr, allowed))} or null (the "
                                        "modality's default)")
        for name in ("edges", "background_first", "bright_tail"):
            if not isinstance(getattr(self, name), bool):
                raise SegmentationError(f"SegmentParams.{name}={getattr(self, name)!r} must be "
                                        "true or false")

    def _check_memory(self) -> None:
        """The SOM's sample order and codebook must fit in a quarter of the machine's memory."""
        need = 8 * (self.som_steps + self.som_refine_steps) + 8 * 8 * self.som_rows * self.som_cols
        total = _physical_memory()
        if total is not None and need > total // 4:
            raise SegmentationError(f"SegmentParams: the self-organising map needs about "
                                    f"{need / 2**30:.1f} GiB (som_steps, som_refine_steps, "
                                    f"som_rows × som_cols); this machine has {total / 2**30:.1f} GiB")

    def replace(self, **changes) -> "SegmentParams":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain dict (JSON types only)."""
        d = dataclasses.asdict(self)
        d["clip_percentiles"] = list(d["clip_percentiles"])
        return d

    def to_json(self) -> str:
        """JSON text; ``SegmentParams.from_json(p.to_json()) == p``."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> "SegmentParams":
        """Build from a dict; unknown keys are an error (a typo must not be silently ignored)."""
        if not isinstance(data, dict):
            raise SegmentationError(f"segmentation parameters must be a JSON object, got "
                                    f"{type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            # k is segment()'s own argument (the CLI's --k), the commonest wrong key
            hint = ("; k, the number of clusters, is not a parameter: give it as segment(k=...) "
                    "or --k") if "k" in unknown else ""
            raise SegmentationError(f"unknown segmentation parameter(s): {', '.join(unknown)} "
                                    f"(known: {', '.join(sorted(known))}){hint}")
        data = dict(data)
        if "clip_percentiles" in data and isinstance(data["clip_percentiles"], list):
            data["clip_percentiles"] = tuple(data["clip_percentiles"])
        try:
            return cls(**data)
        except TypeError as err:
            raise SegmentationError(f"bad segmentation parameters: {err}") from None

    @classmethod
    def from_json(cls, text) -> "SegmentParams":
        """Parse JSON text, or UTF-8 bytes (see :meth:`from_dict`)."""
        if isinstance(text, (bytes, bytearray)):
            try:
                text = bytes(text).decode("utf-8-sig")
            except UnicodeDecodeError as err:
                raise SegmentationError(f"segmentation parameters are not UTF-8 text (byte "
                                        f"{err.start}); save the JSON file as UTF-8") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise SegmentationError(f"segmentation parameters are not valid JSON: {err}") from None
        except RecursionError:
            raise SegmentationError("segmentation parameters: JSON nested too deeply") from None
        except ValueError:  # an integer of more than 4300 digits
            raise SegmentationError("segmentation parameters: a number has thousands of digits") from None
        return cls.from_dict(data)
