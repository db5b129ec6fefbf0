"""The paper's experiments as data: what to train, what to run, under which preset.

An experiment (one table or figure of the paper) is a list of *settings*; a
setting is one benchmark run (an input spec on a set of test cases) with its
*entries* (a stored method label, the registered method, and the trained model
it needs, if any).  Models are *jobs*: a model name, its config overrides and
the data it is trained on.  Jobs with equal keys are trained once and shared
across tables (the noise-free all-category 1k model serves Tables 1, 6, Fig. 9
and is Table 3's all-category reference), and the shipped weights stand in for
the job they match.  The ablation (Table 5) trains its eight models alike, from
scratch with the preset's budget.

Each experiment also owns the paper's claims that its rows test (benchmarks.claims):
which cells they compare, on which metric, against which threshold.

Everything is a pure function of the preset, so a rerun after a kill finds the
same jobs and rows and continues where it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from benchmarks import paper_numbers as paper
from benchmarks.claims import Cell, Claim, Comparison
from data_gen.categories import SHAPENET_CATEGORIES
from data_gen.dataset import ROOM_CATEGORY, DatasetConfig
from data_gen.inputs import InputSpec
from data_gen.scanner import ScanSpec

NOISE_LEVELS = (0.0, 0.0025, 0.005)
# NKF's ridge lambda (nkf.model.NKFConfig.regularization) by input noise, where it differs from the default
# 1e-4: chosen on the zoo's 52 validation shapes with the noisy entries' weights, re-solved at each lambda
# (checkpoints/README.md). At sigma = 0.005, 0.03 gave validation IoU 0.880 against 0.854 at 1e-4 (0.876
# at 0.01, 0.871 at 0.1); at 0.0025 every lambda from 1e-4 to 1e-2 was within 0.003, noise-free 1e-5 to 1e-3
# within 0.001. The paper leaves lambda to the user ("can be used to filter noise"). Neural Splines' default
# was its best there.
NKF_REGULARIZATION = {0.005: 0.03}
SEEN = ("airplane", "lamp", "display", "rifle", "chair", "cabinet")
UNSEEN = ("bench", "car", "loudspeaker", "sofa", "table", "telephone", "watercraft")
FEATURE_DIMS = (8, 16, 32, 64)
FIG9_MODELS = ("nkf", "conv_onet", "onet")
LIG_PATCHES = (0.1, 0.2, 0.3)  # part sizes of LIG's sensitivity table (NKF's Fig. 2 shows 0.3 and 0.1)  # each evaluated at every density with its 1k weights ("-1k")
ABLATION = "ablation"  # the ModelJob tag of the Table 5 models (trained with Preset.ablation_steps)


@dataclass(frozen=True)
class Preset:
    """How big a reproduction is.

    dataset: datagen preset of the object/room data; categories: object categories evaluated.
    per_category / rooms: test shapes per category / test rooms (None: the whole split).
    resolution, metric_samples: extraction grid and surface samples of the metric suite.
    scene_points: input points of the scene experiment (the paper's 10,000; above 5000 points Neural Splines
        and NKF inference solve over Nyström centres, nkf.nystrom).
    scene_train_points: input points the learned scene models are trained with (default: scene_points).
        NKF training keeps the dense differentiable solve, whose Gram over 2 x 10,000 centres (1.6 GB, an
        O(n^3) factorisation per step) is beyond a CPU budget, so `quick` trains at 2000 points and
        tests at 10,000.
    steps, batch_shapes, lr: training budget per model name; val_every: validation cadence.
    densities: input sizes of the Fig. 9 sweep; density_models: the models (of FIG9_MODELS) also retrained at
        each density (every one of FIG9_MODELS is evaluated at every density with its 1k weights).
    fig9_per_category: test shapes per category of the sweep (it multiplies every other cost).
    shipped: whether the shipped weights (trained on `quick`) may stand in for matching jobs.
    data_config: the dataset to build instead of the datagen preset named ``dataset`` (e.g. a tiny one).
    finetune_steps: when set, a job that differs from the all-category noise-free 1k model of its kind
        only in the inputs it sees (noise, partial, density) or in learned point weights starts from that
        model's weights and trains this many steps, instead of ``steps`` from scratch (a CPU budget
        measure; jobs on other categories never start from weights that saw their test categories).
    ablation_steps: training steps of each of the eight Table 5 models, when not ``steps['nkf']`` (they are
        compared with each other only, so a smaller equal budget keeps the comparison fair).
    lig_fit_steps: Adam steps of LIG's test-time fit (0: the trained model's, 200).  On the zoo's validation
        shapes (one per category) the fit gained 0.655 -> 0.698 -> 0.721 IoU from 100 to 200 to 400 steps, at
        6, 10 and 20 s a shape on one thread (checkpoints/README.md).
    """

    name: str
    dataset: str
    categories: tuple[str, ...]
    per_category: int | None
    rooms: int | None
    resolution: int
    metric_samples: int
    scene_points: int
    steps: dict[str, int]
    batch_shapes: dict[str, int]
    lr: dict[str, float]
    val_every: int
    densities: tuple[int, ...]
    density_models: tuple[str, ...]
    fig9_per_category: int | None
    shipped: bool
    data_config: DatasetConfig | None = None
    finetune_steps: dict[str, int] | None = None
    ablation_steps: int | None = None
    scene_train_points: int | None = None
    lig_fit_steps: int = 0


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke", dataset="smoke", categories=("airplane", "chair", "table"), per_category=1, rooms=1,
        resolution=64, metric_samples=20_000, scene_points=1000,
        steps={"nkf": 4, "conv_onet": 4, "conv_onet_pm": 4, "onet": 4, "lig": 4},
        batch_shapes={"nkf": 1, "conv_onet": 1, "conv_onet_pm": 1, "onet": 2, "lig": 1},
        lr={"nkf": 1e-3, "conv_onet": 1e-3, "conv_onet_pm": 1e-3, "onet": 5e-4, "lig": 1e-3}, val_every=4,
        densities=(250, 1000, 3000), density_models=("nkf", "conv_onet", "onet"), fig9_per_category=1,
        shipped=True, finetune_steps={"nkf": 2, "conv_onet": 2, "conv_onet_pm": 2, "onet": 2}),
    "quick": Preset(
        name="quick", dataset="quick", categories=SHAPENET_CATEGORIES, per_category=3, rooms=10,
        resolution=128, metric_samples=100_000, scene_points=10_000, scene_train_points=2000,
        steps={"nkf": 500, "conv_onet": 800, "conv_onet_pm": 800, "onet": 1500, "lig": 800},
        batch_shapes={"nkf": 1, "conv_onet": 1, "conv_onet_pm": 1, "onet": 16, "lig": 4},
        lr={"nkf": 1e-3, "conv_onet": 1e-3, "conv_onet_pm": 1e-3, "onet": 5e-4, "lig": 1e-3}, val_every=50,
        densities=(250, 500, 1000, 2000, 3000), density_models=("nkf", "conv_onet"), fig9_per_category=1,
        shipped=True, finetune_steps={"nkf": 200, "conv_onet": 200, "conv_onet_pm": 200, "onet": 300},
        ablation_steps=300, lig_fit_steps=400),
    "full": Preset(
        name="full", dataset="full", categories=SHAPENET_CATEGORIES, per_category=None, rooms=None,
        resolution=128, metric_samples=100_000, scene_points=10_000,
        steps={"nkf": 200_000, "conv_onet": 300_000, "conv_onet_pm": 300_000, "onet": 300_000, "lig": 300_000},
        batch_shapes={"nkf": 8, "conv_onet": 32, "conv_onet_pm": 32, "onet": 64, "lig": 32},
        lr={"nkf": 1e-4, "conv_onet": 1e-4, "conv_onet_pm": 1e-4, "onet": 1e-4, "lig": 1e-4}, val_every=2000,
        densities=(250, 500, 1000, 2000, 3000), density_models=("nkf", "conv_onet", "onet"), fig9_per_category=None,
        shipped=False, lig_fit_steps=400),
}


@dataclass(frozen=True)
class ModelJob:
    """A model to train: name, config overrides ('a.b' keys) and what it is trained on.

    categories: training categories (empty: every object category); 'room' for scenes.
    walls: for scene models, 'random' (the rooms as built) or 'none' (a wall-free room set).
    tag: a separate copy of an otherwise equal job, trained from scratch with the preset's budget
        (the ablation compares equal budgets, so it does not share the shipped or fine-tuned models).
    """

    model: str
    overrides: tuple[tuple[str, Any], ...] = ()
    categories: tuple[str, ...] = ()
    noise: float = 0.0
    partial: bool = False
    n_points: int = 1000
    l1_weight: float | None = None
    walls: str = "random"
    tag: str = ""

    @property
    def key(self) -> str:
        """A readable, unique folder name."""
        parts = [self.model]
        parts += [f"{k}={v}" for k, v in self.overrides]
        parts.append("all" if not self.categories else "+".join(self.categories))
        parts.append(f"noise={self.noise:g}")
        if self.partial:
            parts.append("partial")
        parts.append(f"n={self.n_points}")
        if self.l1_weight is not None:
            parts.append(f"l1={self.l1_weight:g}")
        if self.walls != "random":
            parts.append(f"walls={self.walls}")
        if self.tag:
            parts.append(self.tag)
        return ",".join(parts)


# overrides a fine-tune may add to its base's config: learned point weights (a new head that starts at the
# unweighted fit) and the ridge lambda (a setting of the solve, not of the network)
FINETUNE_OVERRIDES = ("weighted", "regularization")


def nkf_job(noise: float, weighted: bool = False) -> ModelJob:
    """The all-category 1k NKF job at input noise ``noise``: its lambda (NKF_REGULARIZATION) and point weights."""
    overrides = [("regularization", NKF_REGULARIZATION[noise])] if noise in NKF_REGULARIZATION else []
    if weighted:
        overrides.append(("weighted", True))
    return ModelJob("nkf", tuple(overrides), noise=noise)


def finetune_base(job: ModelJob) -> ModelJob | None:
    """The all-category noise-free 1k job that ``job`` may start from, or None (see Preset.finetune_steps)."""
    rest = tuple((k, v) for k, v in job.overrides if k not in FINETUNE_OVERRIDES)
    base = ModelJob(job.model, rest, l1_weight=job.l1_weight)
    if job.categories or job.walls != "random" or job.tag or job == base:
        return None
    return base


@dataclass(frozen=True)
class Entry:
    """One method in a setting: its stored label, registered method, config overrides and model job."""

    label: str
    method: str
    job: ModelJob | None = None
    overrides: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class SettingKey:
    """Where a setting's rows are shown: its experiment and what tells its settings apart (e.g. 'noise=0')."""

    experiment: str
    variant: str

    def __str__(self) -> str:
        return f"{self.experiment}/{self.variant}"


def table1_key(noise: float) -> SettingKey:
    return SettingKey("table1", f"noise={noise:g}")


def fig9_key(points: int) -> SettingKey:
    return SettingKey("fig9", f"points={points}")


def weighted_key(noise: float) -> SettingKey:
    return SettingKey("weighted", f"noise={noise:g}")


@dataclass(frozen=True)
class Setting:
    """One benchmark run: shown under ``key`` with ``input`` on the test cases of ``categories``.

    entries: its methods, in the order tables show them; params: what the report says of it
    (noise, points, the setting a change is measured against).
    """

    key: SettingKey
    input: InputSpec
    categories: tuple[str, ...]
    entries: tuple[Entry, ...]
    per_category: int | None = None
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def experiment(self) -> str:
        """The stored name of the setting (rows, cells and compute records use it)."""
        return str(self.key)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(e.label for e in self.entries)


@dataclass(frozen=True)
class Experiment:
    """A table or figure of the paper, the claims its rows test, and where it departs from the paper."""

    name: str
    title: str
    settings: tuple[Setting, ...]
    claims: tuple[Claim, ...] = ()
    deviations: tuple[str, ...] = ()


# where every experiment departs from the paper
DEVIATIONS = (
    "Data: 13 procedural categories named after ShapeNet's and synthetic rooms, not ShapeNet or ScanNet.",
    "NKF adds 26 far-field constraints on the box boundary (target +0.05; nkf.model): without them the learned "
    "kernel's far field can take the wrong sign away from thin shapes.",
    "Training: CPU budgets (model zoo recipes, or shorter runs where the models section says so), not days on GPUs.",
    "The noisy, partial-input and weighted models fine-tune their model's all-category noise-free weights "
    "(the paper trains each from scratch); models on other categories or on scenes train from scratch.",
    "Above 5000 input points NS and NKF solve over Nystrom centres (the paper's dense solve stops near 12k points).",
    "NKF's ridge lambda is 0.03 at noise 0.005 and 1e-4 elsewhere, chosen on validation shapes (the paper leaves "
    "lambda to the user); its noise-0.005 models fine-tune with it.",
)


def _learned(label: str, method: str, job: ModelJob) -> Entry:
    return Entry(label, method, job)


def lig_label(patch: float) -> str:
    """The stored label of LIG reconstructing with parts of side ``patch``."""
    return f"lig_p{patch:g}"


def lig_fit(p: Preset) -> tuple[tuple[str, Any], ...]:
    """LIG's reconstruction overrides under ``p``: its test-time fit's steps where the preset sets them."""
    return (("fit_steps", p.lig_fit_steps),) if p.lig_fit_steps else ()


def lig_entries(p: Preset, patches: tuple[float, ...]) -> tuple[Entry, ...]:
    """LIG at each part size: one all-category model (as the paper's LIG), the size set at reconstruction."""
    return tuple(Entry(lig_label(size), "lig", ModelJob("lig"), (("patch", size), *lig_fit(p))) for size in patches)


DISPLAY_NAMES = {"spsr": "SPSR", "onet": "OccNet", "conv_onet": "Conv-OccNet", "conv_onet_pm": "Conv-OccNet*",
                 "ns": "Neural Splines", "nkf": "NKF (ours)", "nkf_weighted": "NKF weighted",
                 "nkf_chairs": "NKF chairs only", "nkf_chairs_armchairs": "NKF chairs + armchairs",
                 "conv_onet_walls": "Conv-OccNet (w. walls)", "conv_onet_no_walls": "Conv-OccNet (w.o. walls)", "lig": "LIG",
                 **{lig_label(p): f"LIG, parts {p:g}" for p in LIG_PATCHES}}


def display_name(label: str) -> str:
    """How reports name a stored method label; '<model>-1k' (Fig. 9's 1k-trained curves) keeps its suffix."""
    if label.endswith("-1k") and label[:-3] in DISPLAY_NAMES:
        return f"{DISPLAY_NAMES[label[:-3]]}-1k"
    return DISPLAY_NAMES.get(label, label)


CLAIM_METRICS = ("iou", "chamfer_l1", "normal_consistency", "fscore_1")


def _paper_iou(table: dict[str, Any], label: str) -> float:
    """The paper's IoU of ``label`` in a {label: {metric: (value, std) or value}} table."""
    value = table[label]["iou"]
    return value[0] if isinstance(value, tuple) else value


def _paper_next(table: dict[str, Any]) -> float:
    """The paper's best IoU other than NKF's."""
    return max(_paper_iou(table, k) for k in table if k != "nkf")


def _paper_pair(table: dict[str, Any], a: str, b: str) -> str:
    return f"IoU {_paper_iou(table, a):.3f} against {_paper_iou(table, b):.3f}"


def _versus(setting: Setting, label: str, metric: str = "iou") -> tuple[Comparison, ...]:
    """``label`` against every other entry of ``setting`` on ``metric``."""
    return tuple(Comparison(Cell(setting.experiment, label), Cell(setting.experiment, e.label), metric)
                 for e in setting.entries if e.label != label)


def table1(p: Preset) -> Experiment:
    settings = []
    for noise in NOISE_LEVELS:
        entries = [Entry("spsr", "spsr")]
        entries += [_learned(m, m, ModelJob(m, noise=noise)) for m in ("onet", "conv_onet", "conv_onet_pm")]
        entries += [Entry("ns", "ns"), _learned("nkf", "nkf", nkf_job(noise))]
        settings.append(Setting(table1_key(noise), InputSpec(1000, noise=noise), p.categories,
                                tuple(entries), p.per_category, {"noise": noise}))
    clean = settings[0].experiment
    claims = (
        Claim("recon_first", "NKF is first on IoU, Chamfer-L1, normal consistency and F-score at every noise level.",
              "Table 1: IoU " + " / ".join(f"{_paper_iou(paper.TABLE1[n], 'nkf'):.3f}" for n in NOISE_LEVELS)
              + " against the next best " + " / ".join(f"{_paper_next(paper.TABLE1[n]):.3f}" for n in NOISE_LEVELS),
              tuple(c for s in settings for m in CLAIM_METRICS for c in _versus(s, "nkf", m))),
        Claim("recon_near_95", "NKF reaches about 95 % IoU from 1k noise-free points (here: at least 0.94).",
              f"Table 1: {_paper_iou(paper.TABLE1[0.0], 'nkf'):.3f}", (Comparison(Cell(clean, "nkf")),),
              threshold=0.94),
        Claim("recon_beats_ns", "The learned kernel improves on Neural Splines' IoU by a clear margin "
              "(here: at least 0.05).", _paper_pair(paper.TABLE1[0.0], "nkf", "ns"),
              (Comparison(Cell(clean, "nkf"), Cell(clean, "ns")),), threshold=0.05),
    )
    return Experiment("table1", "Single-object reconstruction, 1k points, three noise levels (Tables 1 and 8)",
                      tuple(settings), claims)


def table2(p: Preset) -> Experiment:
    entries = tuple(_learned(m, m, ModelJob(m, partial=True)) for m in ("conv_onet", "nkf"))
    setting = Setting(SettingKey("table2", "partial"), InputSpec(1000, partial=True), p.categories, entries, p.per_category)
    claim = Claim("completion_iou", "On completion NKF has a better IoU than Conv-OccNet.",
                  _paper_pair(paper.TABLE2, "nkf", "conv_onet"), _versus(setting, "nkf"))
    return Experiment("table2", "Completion from partial clouds, one model over all categories (Tables 2 and 9)",
                      (setting,), (claim,), ("One completion model over all categories, where the paper trains one per "
                                             "category; the baseline is Conv-OccNet, where the paper's per-category "
                                             "table has Conv-OccNet*. What one model per category changes is "
                                             "measured on single categories under Table 2 "
                                             "(benchmarks.percat_study).",))


def table3(p: Preset) -> Experiment:
    seen = tuple(c for c in SEEN if c in p.categories) or SEEN
    unseen = tuple(c for c in UNSEEN if c in p.categories)
    entries = [_learned(m, m, ModelJob(m, categories=seen)) for m in ("onet", "conv_onet", "conv_onet_pm")]
    # LIG as the paper has it: only an all-category model exists, so its drop is n/a
    entries += [Entry("lig", "lig", ModelJob("lig"), lig_fit(p))]
    entries += [Entry("ns", "ns"), _learned("nkf", "nkf", ModelJob("nkf", categories=seen))]
    reference = str(table1_key(0.0))  # the all-category models on the same shapes
    setting = Setting(SettingKey("table3", "unseen"), InputSpec(1000), unseen, tuple(entries), p.per_category,
                      {"train_categories": seen, "reference": reference})
    patches = Setting(SettingKey("table3", "lig_patch"), InputSpec(1000), unseen, lig_entries(p, LIG_PATCHES),
                      p.per_category, {"patches": LIG_PATCHES})
    claims = (
        Claim("unseen_small_drop", "Out of category NKF's IoU drops by about 1 % against the all-category model "
              "on the same shapes (here: by less than 2 %).", f"Table 3: {100 * paper.TABLE3['nkf']['iou'][1]:+.1f} %",
              (Comparison(Cell(setting.experiment, "nkf"), Cell(reference, "nkf"), relative=True),),
              threshold=-0.02),
        Claim("unseen_best", "Out of category NKF stays best, Neural Splines included.",
              _paper_pair(paper.TABLE3, "nkf", "ns"), _versus(setting, "nkf")),
        Claim("unseen_above_lig", "Out of category NKF is above LIG, whose model saw every category.",
              _paper_pair(paper.TABLE3, "nkf", "lig"),
              tuple(Comparison(Cell(setting.experiment, "nkf"), Cell(setting.experiment, "lig"), m)
                    for m in CLAIM_METRICS)),
    )
    return Experiment("table3", "Out-of-category generalisation: trained on 6 categories, tested on the other 7",
                      (setting, patches), claims,
                      ("LIG is our implementation from its paper's description (baselines/lig.py), trained by our "
                       "trainer on our data; its Table 3 row uses the part size it was trained with, and the "
                       "sensitivity table sets the size at reconstruction.  Its test-time fit runs a fixed number of "
                       "Adam steps (the preset's lig_fit_steps, chosen on validation shapes), not to convergence.",))


def table4(p: Preset) -> Experiment:
    room = (ROOM_CATEGORY,)
    n = p.scene_points
    t = p.scene_train_points or n
    entries = (
        _learned("conv_onet_walls", "conv_onet", ModelJob("conv_onet", categories=room, n_points=t)),
        _learned("conv_onet_no_walls", "conv_onet", ModelJob("conv_onet", categories=room, n_points=t, walls="none")),
        Entry("spsr", "spsr"),
        Entry("ns", "ns"),
        _learned("nkf", "nkf", ModelJob("nkf", categories=room, n_points=t, walls="none")),
    )
    trained = "" if t == n else f" (learned models trained at {t})"
    setting = Setting(SettingKey("table4", "rooms"), InputSpec(n), room, entries, p.rooms, {"points": n, "train_points": t})
    claim = Claim("scenes_half_chamfer", "On scenes NKF's Chamfer distance is about half that of the next best "
                  "method (here: at least 40 % lower than every other).",
                  "Table 4 (ScanNet): Chamfer " + ", ".join(f"{k} {v['chamfer']:.3f}" for k, v in paper.TABLE4.items()),
                  tuple(Comparison(c.a, c.b, "chamfer_l1", relative=True) for c in _versus(setting, "nkf")),
                  threshold=0.4)
    deviation = ("Synthetic rooms, not ScanNet scenes" + (f"; the learned models are trained at {t} points and "
                                                          f"tested at {n}" if t != n else "") + ".",)
    return Experiment("table4", f"Scenes: synthetic rooms, {n} input points{trained}", (setting,), (claim,), deviation)


def table5(p: Preset) -> Experiment:
    entries, grid = [], {}
    for with_l1 in (False, True):
        for d in FEATURE_DIMS:
            job = ModelJob("nkf", overrides=() if d == 16 else (("backbone.features", d),),
                           l1_weight=None if with_l1 else 0.0, tag=ABLATION)
            grid[with_l1, d] = f"nkf_d{d}_{'l1' if with_l1 else 'nol1'}"
            entries.append(_learned(grid[with_l1, d], "nkf", job))
    key = SettingKey("table5", "ablation")
    claim = Claim("l1_helps", "The L1 surface loss improves IoU at every feature dimension.",
                  "Table 5: " + ", ".join(f"d={d} {paper.TABLE5[True][d] - paper.TABLE5[False][d]:+.3f}"
                                          for d in FEATURE_DIMS),
                  tuple(Comparison(Cell(str(key), grid[True, d]), Cell(str(key), grid[False, d])) for d in FEATURE_DIMS))
    return Experiment("table5", "Ablation: feature dimension x L1 surface loss (mean IoU; 8 models, equal budgets)", (
        Setting(key, InputSpec(1000), p.categories, tuple(entries), p.per_category, {"grid": grid}),), (claim,))


def table6(p: Preset) -> Experiment:
    entries = (_learned("nkf_chairs", "nkf", ModelJob("nkf", categories=("chair",))),
               _learned("nkf_chairs_armchairs", "nkf", ModelJob("nkf", categories=("chair", "armchair"))),
               _learned("nkf", "nkf", ModelJob("nkf")))
    key = SettingKey("table6", "chairs")
    paper_value = f"Table 6: {paper.TABLE6['chairs_only']['mean']['iou']:.3f} against {paper.TABLE6['all']['mean']['iou']:.3f}"
    claim = Claim("chairs_only_close", "A model trained only on chairs is only slightly worse than the "
                  "all-category model (here: by less than 0.03 IoU).", paper_value,
                  (Comparison(Cell(str(key), "nkf_chairs"), Cell(str(key), "nkf")),), threshold=-0.03)
    armchairs = Claim("chairs_armchairs_close", "The same with upholstered armchairs among the training chairs, as "
                      "ShapeNet's chair category has them (beyond the paper: our chair generator has none).",
                      paper_value, (Comparison(Cell(str(key), "nkf_chairs_armchairs"), Cell(str(key), "nkf")),),
                      threshold=-0.03)
    return Experiment("table6", "A model trained only on chairs vs the all-category model", (
        Setting(key, InputSpec(1000), p.categories, entries, p.per_category),), (claim, armchairs))


def fig9(p: Preset) -> Experiment:
    settings = []
    for n in p.densities:
        entries = [Entry("ns", "ns")]
        for m in FIG9_MODELS:
            entries.append(_learned(f"{m}-1k", m, ModelJob(m)))
            if n != 1000 and m in p.density_models:
                entries.append(_learned(m, m, ModelJob(m, n_points=n)))
        settings.append(Setting(fig9_key(n), InputSpec(n), p.categories, tuple(entries),
                                p.fig9_per_category, {"points": n}))
    claim = Claim("density_generalises", "NKF trained at 1k points does as well at other densities as NKF "
                  "trained at each (here: within 0.03 IoU).", "Fig. 9: the two curves nearly coincide",
                  tuple(Comparison(Cell(s.experiment, "nkf-1k"), Cell(s.experiment, "nkf")) for s in settings
                        if any(e.label == "nkf" for e in s.entries)), test="within", threshold=0.03)
    return Experiment("fig9", "IoU against the number of input points (Fig. 9)", tuple(settings),
                      (claim,) if claim.comparisons else ())


def weighted(p: Preset) -> Experiment:
    settings = []
    for noise in NOISE_LEVELS[1:]:
        entries = (_learned("nkf", "nkf", nkf_job(noise)), _learned("nkf_weighted", "nkf", nkf_job(noise, weighted=True)))
        settings.append(Setting(weighted_key(noise), InputSpec(1000, noise=noise), p.categories, entries,
                                p.per_category, {"noise": noise}))
    claim = Claim("weights_filter_noise", "Learned point weights (eq. 13) give smoother surfaces under noise than "
                  "the unweighted fit (measured by normal consistency).", "Fig. 5/10: qualitative",
                  tuple(Comparison(Cell(s.experiment, "nkf_weighted"), Cell(s.experiment, "nkf"), "normal_consistency")
                        for s in settings))
    return Experiment("weighted", "Weighted vs unweighted kernel ridge regression under noise (Fig. 5/10)",
                      tuple(settings), (claim,))


def inputs(p: Preset) -> Experiment:
    """Table 1's noise-free methods and models on inputs the paper does not test: normals estimated from the
    points alone, and clouds from virtual depth scans. Each change is read against Table 1's noise-free rows on
    the same shapes."""
    entries = [Entry("spsr", "spsr")]
    entries += [_learned(m, m, ModelJob(m)) for m in ("onet", "conv_onet", "conv_onet_pm")]
    entries += [Entry("ns", "ns"), _learned("nkf", "nkf", ModelJob("nkf"))]
    reference = str(table1_key(0.0))
    scanner = ScanSpec()
    settings = (
        Setting(SettingKey("inputs", "unoriented"), InputSpec(1000, unoriented=True), p.categories, tuple(entries),
                p.per_category, {"reference": reference, "what": "estimated normals"}),
        Setting(SettingKey("inputs", "scan"), InputSpec(1000, scan=scanner), p.categories, tuple(entries),
                p.per_category, {"reference": reference, "what": "virtual scans", "scan": scanner}),
    )
    return Experiment("inputs", "Inputs beyond the paper: estimated normals and virtual range scans, 1k points",
                      settings, (), ("Not in the paper: the models are Table 1's noise-free ones, trained on "
                                     "surface samples with true normals.",))


def fig2(p: Preset) -> Experiment:
    """The paper's Fig. 2 in pictures: one partial cloud, completed by a data-free method (NS), the completion
    models (Conv-OccNet, NKF: Table 2's) and a test-time optimisation at two part sizes (LIG 0.3 and 0.1)."""
    entries = (Entry("ns", "ns"), _learned("conv_onet", "conv_onet", ModelJob("conv_onet", partial=True)),
               *lig_entries(p, (0.3, 0.1)), _learned("nkf", "nkf", ModelJob("nkf", partial=True)))
    category = "watercraft" if "watercraft" in p.categories else p.categories[0]
    setting = Setting(SettingKey("fig2", "partial"), InputSpec(1000, partial=True), (category,), entries, 1)
    return Experiment("fig2", "Fig. 2: a partial cloud completed by a data-free, a feed-forward, a local "
                      "test-time-optimisation method and NKF", (setting,))


BUILDERS = {"table1": table1, "table2": table2, "table3": table3, "table4": table4, "table5": table5,
            "table6": table6, "fig9": fig9, "fig2": fig2, "weighted": weighted, "inputs": inputs}
# Table 7 (timings) is read from the stored rows of Tables 1 and 4; it needs no run of its own.
NAMES = (*BUILDERS, "table7")


def experiments(preset: Preset, names: tuple[str, ...] | None = None) -> list[Experiment]:
    """The experiments ``names`` (default: all) under ``preset``; 'table7' pulls in Tables 1 and 4."""
    wanted = list(names or BUILDERS)
    unknown = sorted(set(wanted) - set(NAMES))
    if unknown:
        raise KeyError(f"unknown experiments: {', '.join(unknown)} (known: {', '.join(NAMES)}, all)")
    if "table7" in wanted:
        wanted += ["table1", "table4"]
    return [BUILDERS[n](preset) for n in dict.fromkeys(wanted) if n in BUILDERS]


def with_extra_methods(exps: list[Experiment], names: tuple[str, ...]) -> list[Experiment]:
    """``exps`` with the registered methods ``names`` added to every setting but the ablation's, after the
    paper's methods. The claims stay as the paper states them: they compare the paper's methods only."""
    if not names:
        return exps
    out = []
    for exp in exps:
        if exp.name == "table5":  # the ablation varies NKF itself; other methods have no cell in its grid
            out.append(exp)
            continue
        settings = tuple(replace(s, entries=s.entries + tuple(Entry(n, n) for n in names if n not in s.labels))
                         for s in exp.settings)
        out.append(replace(exp, settings=settings))
    return out


def jobs(exps: list[Experiment]) -> list[ModelJob]:
    """Every distinct model job the experiments need, in first-use order."""
    seen: dict[str, ModelJob] = {}
    for exp in exps:
        for setting in exp.settings:
            for entry in setting.entries:
                if entry.job is not None:
                    seen.setdefault(entry.job.key, entry.job)
    return list(seen.values())
