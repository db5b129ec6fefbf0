"""The numbers published in the NKF paper, transcribed from its tables.

Source: Williams, Gojcic et al., Neural Fields as Learnable Kernels for 3D
Reconstruction, CVPR 2022.  Every value below is copied as printed (three
decimals for the metrics, milliseconds for the timings); nothing is
recomputed or rounded differently.  The module holds data only, so that reports and tests can set
our measurements beside the published ones.

Keys used throughout
--------------------
- methods: ``"spsr"`` (screened Poisson), ``"onet"`` (OccNet), ``"conv_onet"``
  (C-OccNet), ``"conv_onet_pm"`` (C-OccNet*, Conv-OccNet given the same
  +/- offset points along the normals that NKF and Neural Splines use),
  ``"ns"`` (Neural Splines), ``"nkf"`` (the paper's method, "Ours"),
  ``"lig"`` (Local Implicit Grids);
- metrics: ``"iou"``, ``"chamfer"``, ``"normal_consistency"``, ``"fscore"``;
- noise levels: the standard deviation of the Gaussian noise added to the
  input points, as floats ``0.0``, ``0.0025``, ``0.005``;
- categories: the 13 ShapeNet classes in lower case, in the paper's order
  (see :func:`categories`), plus ``"mean"`` for a table's mean row.

Metric definitions in the paper (Section 4, "Metrics")
-------------------------------------------------------
- IoU: 100k points sampled in the volume around the watertight shape; IoU of
  the inside sets of prediction and ground truth.  Higher is better.
- Chamfer: called "L2 Chamfer Distance" and described as the average shortest
  distance between 100k points sampled on each of the predicted and the
  ground-truth surface (meshes from marching cubes).  Lower is better.  The
  exact form (squared or not, sum or mean of the two directions) and the
  shape normalisation are not stated; its scale differs from this project's
  Chamfer-L1, so paper Chamfer values must not be compared with ours in
  absolute terms -- only orderings and ratios between methods carry over.
- Normal consistency (the paper also calls it "Normal Correlation"): average
  dot product of the normals at nearest-point pairs on the two surfaces, on
  the same 100k samples as Chamfer.  Higher is better.
- F-score (Table 9 only): the paper gives no threshold.

The mean rows of the per-category tables (6, 8, 9) are not the plain average
of the 13 category rows: they agree, to rounding, with an average over test
shapes (each category weighted by its number of test shapes in the usual
ShapeNet split of Occupancy Networks).  This is an observation from the
numbers, not a statement in the paper.
"""

from __future__ import annotations

PAPER = "Williams, Gojcic et al., Neural Fields as Learnable Kernels for 3D Reconstruction, CVPR 2022"

MeanStd = tuple[float, float]
"""(mean, standard deviation) over the test shapes."""
Metrics = dict[str, float]
"""metric -> value"""

Table1 = dict[float, dict[str, dict[str, MeanStd]]]
Table2 = dict[str, dict[str, MeanStd]]
Table3 = dict[str, dict[str, tuple[float, float | None]]]
Table4 = dict[str, Metrics]
Table5 = dict[bool, dict[int, float]]
Table6 = dict[str, dict[str, Metrics]]
Table7 = dict[str, dict[str, float]]
Table8 = dict[float, dict[str, dict[str, Metrics]]]
Table9 = dict[str, dict[str, Metrics]]

CATEGORIES: tuple[str, ...] = (
    "airplane", "bench", "cabinet", "car", "chair", "display", "lamp",
    "loudspeaker", "rifle", "sofa", "table", "telephone", "watercraft",
)
NOISE_LEVELS: tuple[float, ...] = (0.0, 0.0025, 0.005)

# How each method key is labelled in the paper's tables.
METHOD_LABELS: dict[str, str] = {
    "spsr": "SPSR",
    "onet": "OccNet",
    "conv_onet": "C-OccNet",
    "conv_onet_pm": "C-OccNet*",
    "ns": "NS",
    "nkf": "Ours",
    "lig": "LIG",
}


def categories() -> tuple[str, ...]:
    """The 13 ShapeNet categories in the order the paper lists them."""
    return CATEGORIES


# ---------------------------------------------------------------------------
# Table 1: single-object reconstruction on ShapeNet, all 13 categories.
# One model per noise level for the learned methods, 1000 input points with
# normals, Gaussian noise of the given std.  noise -> method -> metric ->
# (mean, std) over the test shapes.
# ---------------------------------------------------------------------------
TABLE1: Table1 = {
    0.0: {
        "spsr": {"iou": (0.772, 0.162), "chamfer": (0.122, 0.069), "normal_consistency": (0.847, 0.061)},
        "onet": {"iou": (0.773, 0.162), "chamfer": (0.068, 0.048), "normal_consistency": (0.902, 0.073)},
        "conv_onet": {"iou": (0.810, 0.116), "chamfer": (0.051, 0.018), "normal_consistency": (0.922, 0.052)},
        "conv_onet_pm": {"iou": (0.823, 0.105), "chamfer": (0.048, 0.016), "normal_consistency": (0.928, 0.048)},
        "ns": {"iou": (0.864, 0.151), "chamfer": (0.051, 0.071), "normal_consistency": (0.926, 0.059)},
        "nkf": {"iou": (0.949, 0.053), "chamfer": (0.024, 0.010), "normal_consistency": (0.954, 0.042)},
    },
    0.0025: {
        "spsr": {"iou": (0.759, 0.163), "chamfer": (0.125, 0.066), "normal_consistency": (0.847, 0.060)},
        "onet": {"iou": (0.771, 0.164), "chamfer": (0.069, 0.051), "normal_consistency": (0.903, 0.072)},
        "conv_onet": {"iou": (0.820, 0.112), "chamfer": (0.049, 0.019), "normal_consistency": (0.924, 0.051)},
        "conv_onet_pm": {"iou": (0.847, 0.094), "chamfer": (0.043, 0.015), "normal_consistency": (0.932, 0.046)},
        "ns": {"iou": (0.831, 0.147), "chamfer": (0.054, 0.064), "normal_consistency": (0.919, 0.057)},
        "nkf": {"iou": (0.914, 0.061), "chamfer": (0.028, 0.010), "normal_consistency": (0.947, 0.043)},
    },
    0.005: {
        "spsr": {"iou": (0.735, 0.169), "chamfer": (0.133, 0.067), "normal_consistency": (0.843, 0.060)},
        "onet": {"iou": (0.699, 0.172), "chamfer": (0.192, 0.137), "normal_consistency": (0.888, 0.074)},
        "conv_onet": {"iou": (0.866, 0.089), "chamfer": (0.080, 0.040), "normal_consistency": (0.937, 0.044)},
        "conv_onet_pm": {"iou": (0.863, 0.088), "chamfer": (0.078, 0.031), "normal_consistency": (0.937, 0.045)},
        "ns": {"iou": (0.791, 0.155), "chamfer": (0.121, 0.167), "normal_consistency": (0.900, 0.055)},
        "nkf": {"iou": (0.883, 0.074), "chamfer": (0.066, 0.018), "normal_consistency": (0.939, 0.041)},
    },
}

# ---------------------------------------------------------------------------
# Table 2: completion from partial point clouds (points from up to 50% of the
# surface, cut along a principal axis), one model per category, averaged over
# all 13 categories.  method -> metric -> (mean, std).
# The paper labels the baseline "C-OccNet" here, while Table 9 (the same
# experiment per category) labels it "C-OccNet*" and has the same mean row;
# the key follows this table's label.
# ---------------------------------------------------------------------------
TABLE2: Table2 = {
    "conv_onet": {"iou": (0.770, 0.152), "chamfer": (0.075, 0.068), "normal_consistency": (0.909, 0.059)},
    "nkf": {"iou": (0.819, 0.171), "chamfer": (0.077, 0.091), "normal_consistency": (0.907, 0.067)},
}

# ---------------------------------------------------------------------------
# Table 3: out-of-category generalisation.  Trained on airplane, lamp,
# display, rifle, chair, cabinet; evaluated on bench, car, loudspeaker, sofa,
# table, telephone, watercraft (noise-free, 1000 points).
# method -> metric -> (value, bracket).  The bracket is the paper's
# "difference in performance with the model trained on all categories":
# - IoU and normal consistency: printed as a percentage ("-20.4%"), stored as
#   a fraction (-0.204); negative means worse than the all-category model.
#   The paper calls it a change in percent without saying whether it is
#   relative or in percentage points, and the reference (the all-category
#   model scored on these 7 categories) is not printed, so the brackets
#   cannot be recomputed from the other tables;
# - Chamfer: printed without sign ("(0.070)"), stored as the absolute
#   increase in Chamfer distance (positive means worse);
# - LIG: "N.A." (None) because only an all-category LIG model was available,
#   so its row is an upper bound rather than a generalisation result;
# - NS is not trained, hence its zero brackets.
# ---------------------------------------------------------------------------
TABLE3: Table3 = {
    "onet": {"iou": (0.603, -0.204), "chamfer": (0.134, 0.070), "normal_consistency": (0.829, -0.083)},
    "conv_onet": {"iou": (0.734, -0.095), "chamfer": (0.074, 0.023), "normal_consistency": (0.895, -0.029)},
    "conv_onet_pm": {"iou": (0.785, -0.049), "chamfer": (0.064, 0.013), "normal_consistency": (0.911, -0.017)},
    "lig": {"iou": (0.518, None), "chamfer": (0.112, None), "normal_consistency": (0.536, None)},
    "ns": {"iou": (0.869, 0.000), "chamfer": (0.049, 0.000), "normal_consistency": (0.924, 0.000)},
    "nkf": {"iou": (0.938, -0.011), "chamfer": (0.028, 0.003), "normal_consistency": (0.939, -0.010)},
}

# ---------------------------------------------------------------------------
# Table 4: scene reconstruction on ScanNet, 10 000 input points per scene,
# learned methods trained on synthetic scenes of ShapeNet objects.
# "conv_onet_walls" / "conv_onet_no_walls": C-OccNet trained with / without
# the synthetic floors and walls.  method -> metric -> mean value.
# ---------------------------------------------------------------------------
TABLE4: Table4 = {
    "conv_onet_walls": {"chamfer": 0.133, "normal_consistency": 0.779},
    "conv_onet_no_walls": {"chamfer": 0.074, "normal_consistency": 0.843},
    "spsr": {"chamfer": 0.060, "normal_consistency": 0.871},
    "ns": {"chamfer": 0.060, "normal_consistency": 0.876},
    "nkf": {"chamfer": 0.032, "normal_consistency": 0.873},
}

# ---------------------------------------------------------------------------
# Table 5: ablation on ShapeNet reconstruction, mean IoU on the test set
# (the noise level is not stated; 0.949 is the noise-free IoU of Table 1).
# with the L1 surface loss -> per-point feature dimension -> IoU.
# ---------------------------------------------------------------------------
TABLE5: Table5 = {
    False: {8: 0.939, 16: 0.941, 32: 0.942, 64: 0.942},
    True: {8: 0.945, 16: 0.947, 32: 0.949, 64: 0.949},
}

# ---------------------------------------------------------------------------
# Table 6: NKF trained on chairs only ("chairs_only") versus NKF trained on
# all 13 categories ("all"), noise-free, 1000 points.  Columns in the paper:
# IoU, Chamfer, NC for the chairs-only model, then the same for the
# all-category model.  model -> category (and "mean") -> metric -> value.
# ---------------------------------------------------------------------------
TABLE6: Table6 = {
    "chairs_only": {
        "airplane": {"iou": 0.922, "chamfer": 0.021, "normal_consistency": 0.945},
        "bench": {"iou": 0.898, "chamfer": 0.024, "normal_consistency": 0.936},
        "cabinet": {"iou": 0.938, "chamfer": 0.043, "normal_consistency": 0.947},
        "car": {"iou": 0.913, "chamfer": 0.037, "normal_consistency": 0.882},
        "chair": {"iou": 0.946, "chamfer": 0.026, "normal_consistency": 0.962},
        "display": {"iou": 0.967, "chamfer": 0.028, "normal_consistency": 0.971},
        "lamp": {"iou": 0.895, "chamfer": 0.040, "normal_consistency": 0.928},
        "loudspeaker": {"iou": 0.931, "chamfer": 0.059, "normal_consistency": 0.935},
        "rifle": {"iou": 0.889, "chamfer": 0.115, "normal_consistency": 0.937},
        "sofa": {"iou": 0.971, "chamfer": 0.025, "normal_consistency": 0.967},
        "table": {"iou": 0.939, "chamfer": 0.028, "normal_consistency": 0.964},
        "telephone": {"iou": 0.985, "chamfer": 0.018, "normal_consistency": 0.986},
        "watercraft": {"iou": 0.936, "chamfer": 0.039, "normal_consistency": 0.934},
        "mean": {"iou": 0.929, "chamfer": 0.036, "normal_consistency": 0.939},
    },
    "all": {
        "airplane": {"iou": 0.951, "chamfer": 0.016, "normal_consistency": 0.962},
        "bench": {"iou": 0.908, "chamfer": 0.022, "normal_consistency": 0.940},
        "cabinet": {"iou": 0.968, "chamfer": 0.028, "normal_consistency": 0.962},
        "car": {"iou": 0.937, "chamfer": 0.030, "normal_consistency": 0.913},
        "chair": {"iou": 0.943, "chamfer": 0.027, "normal_consistency": 0.960},
        "display": {"iou": 0.976, "chamfer": 0.023, "normal_consistency": 0.978},
        "lamp": {"iou": 0.920, "chamfer": 0.024, "normal_consistency": 0.940},
        "loudspeaker": {"iou": 0.965, "chamfer": 0.033, "normal_consistency": 0.952},
        "rifle": {"iou": 0.957, "chamfer": 0.012, "normal_consistency": 0.970},
        "sofa": {"iou": 0.974, "chamfer": 0.024, "normal_consistency": 0.969},
        "table": {"iou": 0.951, "chamfer": 0.025, "normal_consistency": 0.969},
        "telephone": {"iou": 0.988, "chamfer": 0.017, "normal_consistency": 0.988},
        "watercraft": {"iou": 0.955, "chamfer": 0.019, "normal_consistency": 0.950},
        "mean": {"iou": 0.949, "chamfer": 0.024, "normal_consistency": 0.954},
    },
}

# ---------------------------------------------------------------------------
# Table 7: NKF inference time per stage, in milliseconds.
# setting -> stage ("encoder", "decoder", "solve", "eval") -> ms.
# ---------------------------------------------------------------------------
TABLE7: Table7 = {
    "shapenet": {"encoder": 12.9, "decoder": 0.3, "solve": 35.0, "eval": 637.0},
    "scannet": {"encoder": 498.8, "decoder": 5.0, "solve": 6059.0, "eval": 93454.0},
}

# The settings behind Table 7.  The caption and the appendix text disagree on
# the ScanNet input size and on the number of evaluation points; both are
# kept.
TABLE7_SETTINGS: dict[str, str] = {
    "shapenet": "1k input points; field evaluated on a 128^3 grid (2.1M points)",
    "scannet": (
        "caption: 10k input points and 16.9M evaluation points; "
        "appendix D text: 8000 input points and a 256^3 grid (16.78M points)"
    ),
    "hardware": "Quadro GV100 GPU; kernel evaluation written as a single monolithic CUDA kernel",
}

# ---------------------------------------------------------------------------
# Table 8: per-category ShapeNet reconstruction (the experiment of Table 1).
# noise -> method -> category (and "mean") -> metric -> value.
# ---------------------------------------------------------------------------
TABLE8: Table8 = {
    0.0: {
        "onet": {
            "airplane": {"iou": 0.752, "chamfer": 0.054, "normal_consistency": 0.900},
            "bench": {"iou": 0.713, "chamfer": 0.052, "normal_consistency": 0.889},
            "cabinet": {"iou": 0.869, "chamfer": 0.060, "normal_consistency": 0.931},
            "car": {"iou": 0.841, "chamfer": 0.069, "normal_consistency": 0.896},
            "chair": {"iou": 0.740, "chamfer": 0.076, "normal_consistency": 0.896},
            "display": {"iou": 0.825, "chamfer": 0.062, "normal_consistency": 0.932},
            "lamp": {"iou": 0.550, "chamfer": 0.144, "normal_consistency": 0.819},
            "loudspeaker": {"iou": 0.833, "chamfer": 0.090, "normal_consistency": 0.910},
            "rifle": {"iou": 0.678, "chamfer": 0.057, "normal_consistency": 0.860},
            "sofa": {"iou": 0.876, "chamfer": 0.055, "normal_consistency": 0.939},
            "table": {"iou": 0.768, "chamfer": 0.059, "normal_consistency": 0.923},
            "telephone": {"iou": 0.915, "chamfer": 0.035, "normal_consistency": 0.973},
            "watercraft": {"iou": 0.737, "chamfer": 0.083, "normal_consistency": 0.870},
            "mean": {"iou": 0.773, "chamfer": 0.068, "normal_consistency": 0.902},
        },
        "conv_onet_pm": {
            "airplane": {"iou": 0.811, "chamfer": 0.036, "normal_consistency": 0.927},
            "bench": {"iou": 0.723, "chamfer": 0.045, "normal_consistency": 0.900},
            "cabinet": {"iou": 0.898, "chamfer": 0.049, "normal_consistency": 0.950},
            "car": {"iou": 0.873, "chamfer": 0.051, "normal_consistency": 0.898},
            "chair": {"iou": 0.811, "chamfer": 0.051, "normal_consistency": 0.933},
            "display": {"iou": 0.854, "chamfer": 0.048, "normal_consistency": 0.960},
            "lamp": {"iou": 0.751, "chamfer": 0.058, "normal_consistency": 0.902},
            "loudspeaker": {"iou": 0.892, "chamfer": 0.059, "normal_consistency": 0.938},
            "rifle": {"iou": 0.757, "chamfer": 0.038, "normal_consistency": 0.915},
            "sofa": {"iou": 0.893, "chamfer": 0.047, "normal_consistency": 0.952},
            "table": {"iou": 0.785, "chamfer": 0.048, "normal_consistency": 0.948},
            "telephone": {"iou": 0.904, "chamfer": 0.035, "normal_consistency": 0.979},
            "watercraft": {"iou": 0.825, "chamfer": 0.046, "normal_consistency": 0.909},
            "mean": {"iou": 0.823, "chamfer": 0.048, "normal_consistency": 0.928},
        },
        "ns": {
            "airplane": {"iou": 0.775, "chamfer": 0.103, "normal_consistency": 0.898},
            "bench": {"iou": 0.768, "chamfer": 0.065, "normal_consistency": 0.901},
            "cabinet": {"iou": 0.921, "chamfer": 0.041, "normal_consistency": 0.939},
            "car": {"iou": 0.911, "chamfer": 0.037, "normal_consistency": 0.903},
            "chair": {"iou": 0.858, "chamfer": 0.045, "normal_consistency": 0.933},
            "display": {"iou": 0.938, "chamfer": 0.030, "normal_consistency": 0.964},
            "lamp": {"iou": 0.834, "chamfer": 0.047, "normal_consistency": 0.915},
            "loudspeaker": {"iou": 0.938, "chamfer": 0.041, "normal_consistency": 0.945},
            "rifle": {"iou": 0.936, "chamfer": 0.021, "normal_consistency": 0.960},
            "sofa": {"iou": 0.927, "chamfer": 0.041, "normal_consistency": 0.949},
            "table": {"iou": 0.801, "chamfer": 0.065, "normal_consistency": 0.926},
            "telephone": {"iou": 0.969, "chamfer": 0.021, "normal_consistency": 0.983},
            "watercraft": {"iou": 0.894, "chamfer": 0.044, "normal_consistency": 0.930},
            "mean": {"iou": 0.864, "chamfer": 0.051, "normal_consistency": 0.926},
        },
        "nkf": {
            "airplane": {"iou": 0.951, "chamfer": 0.016, "normal_consistency": 0.962},
            "bench": {"iou": 0.908, "chamfer": 0.022, "normal_consistency": 0.940},
            "cabinet": {"iou": 0.968, "chamfer": 0.028, "normal_consistency": 0.962},
            "car": {"iou": 0.937, "chamfer": 0.030, "normal_consistency": 0.913},
            "chair": {"iou": 0.943, "chamfer": 0.027, "normal_consistency": 0.960},
            "display": {"iou": 0.976, "chamfer": 0.023, "normal_consistency": 0.978},
            "lamp": {"iou": 0.920, "chamfer": 0.024, "normal_consistency": 0.940},
            "loudspeaker": {"iou": 0.965, "chamfer": 0.033, "normal_consistency": 0.952},
            "rifle": {"iou": 0.957, "chamfer": 0.012, "normal_consistency": 0.970},
            "sofa": {"iou": 0.974, "chamfer": 0.024, "normal_consistency": 0.969},
            "table": {"iou": 0.951, "chamfer": 0.025, "normal_consistency": 0.969},
            "telephone": {"iou": 0.988, "chamfer": 0.017, "normal_consistency": 0.988},
            "watercraft": {"iou": 0.955, "chamfer": 0.019, "normal_consistency": 0.950},
            "mean": {"iou": 0.949, "chamfer": 0.024, "normal_consistency": 0.954},
        },
    },
    0.0025: {
        "onet": {
            "airplane": {"iou": 0.739, "chamfer": 0.057, "normal_consistency": 0.904},
            "bench": {"iou": 0.713, "chamfer": 0.053, "normal_consistency": 0.889},
            "cabinet": {"iou": 0.871, "chamfer": 0.061, "normal_consistency": 0.933},
            "car": {"iou": 0.839, "chamfer": 0.068, "normal_consistency": 0.895},
            "chair": {"iou": 0.740, "chamfer": 0.077, "normal_consistency": 0.896},
            "display": {"iou": 0.818, "chamfer": 0.063, "normal_consistency": 0.932},
            "lamp": {"iou": 0.547, "chamfer": 0.153, "normal_consistency": 0.824},
            "loudspeaker": {"iou": 0.829, "chamfer": 0.091, "normal_consistency": 0.912},
            "rifle": {"iou": 0.678, "chamfer": 0.058, "normal_consistency": 0.865},
            "sofa": {"iou": 0.879, "chamfer": 0.055, "normal_consistency": 0.937},
            "table": {"iou": 0.768, "chamfer": 0.059, "normal_consistency": 0.924},
            "telephone": {"iou": 0.909, "chamfer": 0.036, "normal_consistency": 0.973},
            "watercraft": {"iou": 0.732, "chamfer": 0.086, "normal_consistency": 0.874},
            "mean": {"iou": 0.771, "chamfer": 0.069, "normal_consistency": 0.903},
        },
        "conv_onet_pm": {
            "airplane": {"iou": 0.825, "chamfer": 0.034, "normal_consistency": 0.928},
            "bench": {"iou": 0.758, "chamfer": 0.040, "normal_consistency": 0.906},
            "cabinet": {"iou": 0.916, "chamfer": 0.044, "normal_consistency": 0.953},
            "car": {"iou": 0.877, "chamfer": 0.052, "normal_consistency": 0.902},
            "chair": {"iou": 0.837, "chamfer": 0.045, "normal_consistency": 0.937},
            "display": {"iou": 0.890, "chamfer": 0.039, "normal_consistency": 0.963},
            "lamp": {"iou": 0.774, "chamfer": 0.050, "normal_consistency": 0.907},
            "loudspeaker": {"iou": 0.910, "chamfer": 0.052, "normal_consistency": 0.943},
            "rifle": {"iou": 0.783, "chamfer": 0.033, "normal_consistency": 0.919},
            "sofa": {"iou": 0.913, "chamfer": 0.041, "normal_consistency": 0.956},
            "table": {"iou": 0.832, "chamfer": 0.040, "normal_consistency": 0.953},
            "telephone": {"iou": 0.931, "chamfer": 0.029, "normal_consistency": 0.980},
            "watercraft": {"iou": 0.843, "chamfer": 0.041, "normal_consistency": 0.913},
            "mean": {"iou": 0.847, "chamfer": 0.043, "normal_consistency": 0.932},
        },
        "ns": {
            "airplane": {"iou": 0.729, "chamfer": 0.103, "normal_consistency": 0.888},
            "bench": {"iou": 0.723, "chamfer": 0.068, "normal_consistency": 0.892},
            "cabinet": {"iou": 0.905, "chamfer": 0.045, "normal_consistency": 0.934},
            "car": {"iou": 0.892, "chamfer": 0.041, "normal_consistency": 0.896},
            "chair": {"iou": 0.825, "chamfer": 0.050, "normal_consistency": 0.926},
            "display": {"iou": 0.902, "chamfer": 0.036, "normal_consistency": 0.958},
            "lamp": {"iou": 0.784, "chamfer": 0.053, "normal_consistency": 0.906},
            "loudspeaker": {"iou": 0.922, "chamfer": 0.046, "normal_consistency": 0.940},
            "rifle": {"iou": 0.860, "chamfer": 0.023, "normal_consistency": 0.947},
            "sofa": {"iou": 0.905, "chamfer": 0.047, "normal_consistency": 0.942},
            "table": {"iou": 0.772, "chamfer": 0.065, "normal_consistency": 0.922},
            "telephone": {"iou": 0.932, "chamfer": 0.027, "normal_consistency": 0.975},
            "watercraft": {"iou": 0.857, "chamfer": 0.050, "normal_consistency": 0.918},
            "mean": {"iou": 0.831, "chamfer": 0.054, "normal_consistency": 0.919},
        },
        "nkf": {
            "airplane": {"iou": 0.905, "chamfer": 0.020, "normal_consistency": 0.953},
            "bench": {"iou": 0.867, "chamfer": 0.025, "normal_consistency": 0.935},
            "cabinet": {"iou": 0.952, "chamfer": 0.031, "normal_consistency": 0.959},
            "car": {"iou": 0.921, "chamfer": 0.033, "normal_consistency": 0.911},
            "chair": {"iou": 0.912, "chamfer": 0.030, "normal_consistency": 0.956},
            "display": {"iou": 0.953, "chamfer": 0.026, "normal_consistency": 0.975},
            "lamp": {"iou": 0.880, "chamfer": 0.026, "normal_consistency": 0.936},
            "loudspeaker": {"iou": 0.952, "chamfer": 0.035, "normal_consistency": 0.952},
            "rifle": {"iou": 0.904, "chamfer": 0.016, "normal_consistency": 0.960},
            "sofa": {"iou": 0.956, "chamfer": 0.028, "normal_consistency": 0.966},
            "table": {"iou": 0.917, "chamfer": 0.028, "normal_consistency": 0.966},
            "telephone": {"iou": 0.969, "chamfer": 0.020, "normal_consistency": 0.986},
            "watercraft": {"iou": 0.926, "chamfer": 0.022, "normal_consistency": 0.945},
            "mean": {"iou": 0.919, "chamfer": 0.027, "normal_consistency": 0.945},
        },
    },
    0.005: {
        "onet": {
            "airplane": {"iou": 0.675, "chamfer": 0.155, "normal_consistency": 0.890},
            "bench": {"iou": 0.589, "chamfer": 0.160, "normal_consistency": 0.860},
            "cabinet": {"iou": 0.802, "chamfer": 0.181, "normal_consistency": 0.914},
            "car": {"iou": 0.804, "chamfer": 0.182, "normal_consistency": 0.891},
            "chair": {"iou": 0.652, "chamfer": 0.217, "normal_consistency": 0.884},
            "display": {"iou": 0.742, "chamfer": 0.170, "normal_consistency": 0.922},
            "lamp": {"iou": 0.478, "chamfer": 0.421, "normal_consistency": 0.802},
            "loudspeaker": {"iou": 0.785, "chamfer": 0.236, "normal_consistency": 0.899},
            "rifle": {"iou": 0.600, "chamfer": 0.151, "normal_consistency": 0.832},
            "sofa": {"iou": 0.818, "chamfer": 0.159, "normal_consistency": 0.925},
            "table": {"iou": 0.663, "chamfer": 0.168, "normal_consistency": 0.906},
            "telephone": {"iou": 0.847, "chamfer": 0.107, "normal_consistency": 0.966},
            "watercraft": {"iou": 0.695, "chamfer": 0.216, "normal_consistency": 0.861},
            "mean": {"iou": 0.699, "chamfer": 0.192, "normal_consistency": 0.888},
        },
        "conv_onet_pm": {
            "airplane": {"iou": 0.839, "chamfer": 0.062, "normal_consistency": 0.933},
            "bench": {"iou": 0.779, "chamfer": 0.073, "normal_consistency": 0.911},
            "cabinet": {"iou": 0.928, "chamfer": 0.078, "normal_consistency": 0.958},
            "car": {"iou": 0.888, "chamfer": 0.095, "normal_consistency": 0.905},
            "chair": {"iou": 0.859, "chamfer": 0.081, "normal_consistency": 0.944},
            "display": {"iou": 0.914, "chamfer": 0.067, "normal_consistency": 0.968},
            "lamp": {"iou": 0.796, "chamfer": 0.099, "normal_consistency": 0.914},
            "loudspeaker": {"iou": 0.924, "chamfer": 0.091, "normal_consistency": 0.947},
            "rifle": {"iou": 0.807, "chamfer": 0.060, "normal_consistency": 0.925},
            "sofa": {"iou": 0.929, "chamfer": 0.072, "normal_consistency": 0.961},
            "table": {"iou": 0.859, "chamfer": 0.072, "normal_consistency": 0.957},
            "telephone": {"iou": 0.944, "chamfer": 0.050, "normal_consistency": 0.982},
            "watercraft": {"iou": 0.863, "chamfer": 0.074, "normal_consistency": 0.921},
            "mean": {"iou": 0.863, "chamfer": 0.078, "normal_consistency": 0.937},
        },
        "ns": {
            "airplane": {"iou": 0.758, "chamfer": 0.098, "normal_consistency": 0.886},
            "bench": {"iou": 0.673, "chamfer": 0.161, "normal_consistency": 0.876},
            "cabinet": {"iou": 0.881, "chamfer": 0.105, "normal_consistency": 0.920},
            "car": {"iou": 0.869, "chamfer": 0.095, "normal_consistency": 0.879},
            "chair": {"iou": 0.779, "chamfer": 0.119, "normal_consistency": 0.910},
            "display": {"iou": 0.858, "chamfer": 0.091, "normal_consistency": 0.940},
            "lamp": {"iou": 0.701, "chamfer": 0.171, "normal_consistency": 0.868},
            "loudspeaker": {"iou": 0.900, "chamfer": 0.108, "normal_consistency": 0.925},
            "rifle": {"iou": 0.774, "chamfer": 0.068, "normal_consistency": 0.906},
            "sofa": {"iou": 0.889, "chamfer": 0.095, "normal_consistency": 0.931},
            "table": {"iou": 0.704, "chamfer": 0.167, "normal_consistency": 0.898},
            "telephone": {"iou": 0.892, "chamfer": 0.072, "normal_consistency": 0.958},
            "watercraft": {"iou": 0.808, "chamfer": 0.147, "normal_consistency": 0.890},
            "mean": {"iou": 0.791, "chamfer": 0.121, "normal_consistency": 0.900},
        },
        "nkf": {
            "airplane": {"iou": 0.852, "chamfer": 0.053, "normal_consistency": 0.937},
            "bench": {"iou": 0.813, "chamfer": 0.062, "normal_consistency": 0.922},
            "cabinet": {"iou": 0.936, "chamfer": 0.070, "normal_consistency": 0.952},
            "car": {"iou": 0.899, "chamfer": 0.077, "normal_consistency": 0.902},
            "chair": {"iou": 0.876, "chamfer": 0.071, "normal_consistency": 0.946},
            "display": {"iou": 0.924, "chamfer": 0.061, "normal_consistency": 0.967},
            "lamp": {"iou": 0.827, "chamfer": 0.065, "normal_consistency": 0.921},
            "loudspeaker": {"iou": 0.937, "chamfer": 0.080, "normal_consistency": 0.946},
            "rifle": {"iou": 0.850, "chamfer": 0.045, "normal_consistency": 0.943},
            "sofa": {"iou": 0.936, "chamfer": 0.065, "normal_consistency": 0.957},
            "table": {"iou": 0.873, "chamfer": 0.066, "normal_consistency": 0.956},
            "telephone": {"iou": 0.945, "chamfer": 0.049, "normal_consistency": 0.980},
            "watercraft": {"iou": 0.890, "chamfer": 0.056, "normal_consistency": 0.931},
            "mean": {"iou": 0.883, "chamfer": 0.066, "normal_consistency": 0.939},
        },
    },
}

# ---------------------------------------------------------------------------
# Table 9: per-category completion (the experiment of Table 2).
# method -> category (and "mean") -> metric -> value.
# The paper heads the normal-consistency baseline column "C-OccNet" but the
# other three "C-OccNet*"; it is taken to be the same method, C-OccNet*, and
# stored under "conv_onet_pm" for all four metrics.
# ---------------------------------------------------------------------------
TABLE9: Table9 = {
    "conv_onet_pm": {
        "airplane": {"iou": 0.800, "chamfer": 0.048, "normal_consistency": 0.926, "fscore": 0.921},
        "bench": {"iou": 0.615, "chamfer": 0.082, "normal_consistency": 0.868, "fscore": 0.808},
        "cabinet": {"iou": 0.834, "chamfer": 0.079, "normal_consistency": 0.924, "fscore": 0.784},
        "car": {"iou": 0.862, "chamfer": 0.059, "normal_consistency": 0.899, "fscore": 0.859},
        "chair": {"iou": 0.731, "chamfer": 0.092, "normal_consistency": 0.906, "fscore": 0.805},
        "display": {"iou": 0.768, "chamfer": 0.088, "normal_consistency": 0.921, "fscore": 0.774},
        "lamp": {"iou": 0.620, "chamfer": 0.138, "normal_consistency": 0.864, "fscore": 0.751},
        "loudspeaker": {"iou": 0.808, "chamfer": 0.101, "normal_consistency": 0.904, "fscore": 0.701},
        "rifle": {"iou": 0.746, "chamfer": 0.045, "normal_consistency": 0.899, "fscore": 0.915},
        "sofa": {"iou": 0.837, "chamfer": 0.073, "normal_consistency": 0.923, "fscore": 0.823},
        "table": {"iou": 0.730, "chamfer": 0.075, "normal_consistency": 0.925, "fscore": 0.851},
        "telephone": {"iou": 0.886, "chamfer": 0.046, "normal_consistency": 0.964, "fscore": 0.920},
        "watercraft": {"iou": 0.761, "chamfer": 0.067, "normal_consistency": 0.887, "fscore": 0.829},
        "mean": {"iou": 0.770, "chamfer": 0.075, "normal_consistency": 0.909, "fscore": 0.837},
    },
    "nkf": {
        "airplane": {"iou": 0.844, "chamfer": 0.054, "normal_consistency": 0.919, "fscore": 0.916},
        "bench": {"iou": 0.705, "chamfer": 0.086, "normal_consistency": 0.872, "fscore": 0.853},
        "cabinet": {"iou": 0.881, "chamfer": 0.067, "normal_consistency": 0.918, "fscore": 0.872},
        "car": {"iou": 0.891, "chamfer": 0.047, "normal_consistency": 0.899, "fscore": 0.912},
        "chair": {"iou": 0.790, "chamfer": 0.091, "normal_consistency": 0.910, "fscore": 0.854},
        "display": {"iou": 0.850, "chamfer": 0.079, "normal_consistency": 0.925, "fscore": 0.876},
        "lamp": {"iou": 0.685, "chamfer": 0.159, "normal_consistency": 0.866, "fscore": 0.797},
        "loudspeaker": {"iou": 0.851, "chamfer": 0.105, "normal_consistency": 0.902, "fscore": 0.814},
        "rifle": {"iou": 0.809, "chamfer": 0.051, "normal_consistency": 0.904, "fscore": 0.907},
        "sofa": {"iou": 0.864, "chamfer": 0.075, "normal_consistency": 0.916, "fscore": 0.866},
        "table": {"iou": 0.777, "chamfer": 0.089, "normal_consistency": 0.911, "fscore": 0.863},
        "telephone": {"iou": 0.906, "chamfer": 0.048, "normal_consistency": 0.958, "fscore": 0.922},
        "watercraft": {"iou": 0.830, "chamfer": 0.061, "normal_consistency": 0.912, "fscore": 0.884},
        "mean": {"iou": 0.819, "chamfer": 0.077, "normal_consistency": 0.907, "fscore": 0.875},
    },
}
