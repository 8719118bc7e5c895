"""The spread of the suite's trained or fitted thresholds over seeds and thread counts (issue 29).

Seeded code is deterministic on one machine, but another CPU's vector units and thread splits
round floats differently, and a short training amplifies that into another trajectory. Seeds
and 1 / 2 threads stand in for that variation here: each case runs the exact code path of its
test (the test module's own helpers, imported from tests/) with the seeds varied, and prints the
mean, standard deviation, range, the test's threshold and its distance in standard deviations,
and what a trivial (untrained or majority-class) model scores on the same points.

    .venv/bin/python benchmarks/threshold_spread.py            # every case
    .venv/bin/python benchmarks/threshold_spread.py salsanext_loss_ratio --seeds 6

Not a timing: nothing here is a speed claim.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]


def test_module(relative: str):
    """A test module by path (the suite has no packages: pytest imports them by file)."""
    path = REPO / "tests" / relative
    spec = importlib.util.spec_from_file_location(path.stem + "_spread", path)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(path.parent))
    spec.loader.exec_module(module)
    return module


@dataclass
class Case:
    name: str
    run: Callable[[int], dict]           # seed -> {value: measured}, under the current threads
    thresholds: dict                     # value -> (threshold, ">" or "<"), as the test asserts
    trivial: str                         # what an untrained / majority model gives, in words


CASES: dict[str, Case] = {}


def case(name: str, thresholds: dict, trivial: str):
    def register(fn):
        CASES[name] = Case(name, fn, thresholds, trivial)
        return fn
    return register


def set_threads(n: int) -> None:
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(n)
    threadpool_limits(n)


# --- cases ------------------------------------------------------------------------------------
# Each case returns {name: value} for one seed; several values of one run share its cost.

@case("predict_cli", {"oa": (0.72, ">")}, "majority class 0.55-0.59 of test_area1's points")
def predict_cli(seed: int, scene=None) -> dict:
    """tests/classic/test_predict_cli.py: a 20-tree forest on the scene's train area, test_area1."""
    import numpy as np
    from pcss.classic.apply import predict_cloud
    from pcss.classic.model_io import load_model

    cli = test_module("classic/test_predict_cli.py")
    scene = als_scene(3 + seed // 3)
    saved = load_model(cli.train_forest(scene, seed=seed % 3))
    cloud, _, tile, _ = scene[3]
    truth = tile.column("class").to_numpy()
    keep = truth >= 0
    labels = predict_cloud(saved, cloud, fill="nearest", codes="index").class_index
    return {"oa": float(np.mean(labels[keep] == truth[keep])),
            "majority": float(np.bincount(truth[keep]).max() / keep.sum())}


_SCENES: dict = {}


def als_scene(seed: int):
    """tests/classic/conftest.py's scene for a scene seed (cached: threads do not change it)."""
    import tempfile

    if seed not in _SCENES:
        _SCENES[seed] = test_module("classic/conftest.py").make_als_scene(Path(tempfile.mkdtemp()), seed)
    return _SCENES[seed]


@case("classifiers_blobs", {f"{n}": (0.9, ">") for n in
                            ("lda", "rf", "gnb", "lr", "mlp", "dt", "svm", "knn")}, "chance 1/3")
def classifiers_blobs(seed: int) -> dict:
    """tests/classic/test_classifiers.py: each classifier on three Gaussian blobs."""
    m = test_module("classic/test_classifiers.py")
    X, y = m.make_blobs(seed)
    return {n: float((m.fit_on_blobs(n, X, y, seed=3 + seed)[1] == y[400:]).mean()) for n in m.ORDER}


@case("height_above_ground", {"oa": (0.9, ">"), "area2_hag": (0.95, ">")},
      "majority class 0.55-0.59 of test_area1's points")
def height_above_ground(seed: int) -> dict:
    """tests/classic/test_height_above_ground.py: a forest on height above the fitted ground."""
    import tempfile

    import numpy as np
    from pcss.classic.jobs import evaluate_cell, train_cell
    from pcss.features.ground import GroundSettings, fit_ground

    hag = test_module("classic/test_height_above_ground.py")
    out, names, train, test = als_scene(3 + seed // 3)
    settings = GroundSettings(max_window=20.0)
    model = Path(tempfile.mkdtemp()) / "rf_hag.pcssmodel"
    train_cell([train[1]], [train[2]], "r1.5", "rf", {"n_estimators": 20}, names, model_path=model,
               sample=None, seed=seed % 3, feature_names=hag.HAG, ground=fit_ground(train[3], settings),
               ground_settings={"max_window": 20.0}, run={"dataset": "synthetic_als"})
    doc = evaluate_cell(model, [test[1]], [test[2]], split="test_area1", ground=fit_ground(test[3], settings))
    truth = test[2].column("class").to_numpy()
    # the demo's comparison (tests/workflow/test_demo.py): test_area2, whose ground lies above any
    # in training, with height above ground and with absolute z
    area2 = area_of(out, "test_area2")
    default = model.with_name("rf.pcssmodel")
    train_cell([train[1]], [train[2]], "r1.5", "rf", {"n_estimators": 20}, names, model_path=default,
               sample=None, seed=seed % 3, run={"dataset": "synthetic_als"})
    hag2 = evaluate_cell(model, [area2[1]], [area2[2]], split="test_area2", ground=fit_ground(area2[3], settings))
    z2 = evaluate_cell(default, [area2[1]], [area2[2]], split="test_area2")
    return {"oa": doc["overall_accuracy"], "majority": float(np.bincount(truth[truth >= 0]).max() / (truth >= 0).sum()),
            "area2_hag": hag2["overall_accuracy"], "area2_z": z2["overall_accuracy"],
            "area2_hag_over_z": hag2["overall_accuracy"] - z2["overall_accuracy"]}


def area_of(out: Path, name: str):
    """(cloud, r1.5 features, tile, xyz) of another area of a cached scene, as the conftest makes them."""
    key = (str(out), name)
    if key not in _SCENES:
        _SCENES[key] = test_module("classic/conftest.py").scene_area(out, name)
    return _SCENES[key]


@case("normalise", {"oa_per_cloud_zscore": (0.8, ">"), "oa_per_cloud_minmax": (0.8, ">"),
                    "moved_share": (0.05, ">")},
      "majority 0.55-0.59; moved_share of a model blind to z: 0")
def normalise(seed: int) -> dict:
    """tests/classic/test_normalise.py: LDA per-cloud modes on test_area1; labels moved by z + 50."""
    import tempfile

    import numpy as np
    import pyarrow as pa
    from pcss.classic.apply import predict_cloud
    from pcss.classic.jobs import evaluate_cell, train_cell
    from pcss.classic.model_io import load_model

    out, names, train, test = als_scene(3 + seed)
    folder, values = Path(tempfile.mkdtemp()), {}
    for mode in ("per_cloud_zscore", "per_cloud_minmax", "train"):
        model = folder / f"lda_{mode}.pcssmodel"
        train_cell([train[1]], [train[2]], "r1.5", "lda", {}, names, model_path=model, sample=None, seed=0,
                   normalisation=mode, run={"dataset": "synthetic_als"})
        if mode != "train":
            values[f"oa_{mode}"] = evaluate_cell(model, [test[1]], [test[2]], split="test_area1")["overall_accuracy"]
    cloud, saved = test[0], load_model(model)
    moved = cloud.set_column(2, "z", pa.array(cloud.column("z").to_numpy() + 50.0))
    a = predict_cloud(saved, cloud, fill="none", codes="index").class_index
    b = predict_cloud(saved, moved, fill="none", codes="index").class_index
    values["moved_share"] = float(np.mean(a != b))
    return values


@case("classic_jobs", {"oa": (0.9, ">"), "impurity_first": (0.5, ">"), "permutation_first": (0.5, ">")},
      "majority about 0.36 of the toy points; a ranking by chance puts planarity first 1 time in 3")
def classic_jobs(seed: int) -> dict:
    """tests/classic/test_jobs.py: the toy problem's forest, its evaluation and importance ranks."""
    import tempfile

    from pcss.classic.jobs import evaluate_cell, importance_cell, train_cell

    m = test_module("classic/test_jobs.py")
    tmp = Path(tempfile.mkdtemp())
    feats, tiles = m._split(tmp, "train", 600, seed)
    train_cell(feats, tiles, "r1", "rf", {"n_estimators": 10}, m.NAMES, model_path=tmp / "rf.pcssmodel",
               sample=300, seed=1 + seed, threads=1, feature_names=m.FEATURES, run={"dataset": "toy"})
    test = m._split(tmp, "test", 400, 5 + seed)
    doc = evaluate_cell(tmp / "rf.pcssmodel", *test, threads=1, split="test")
    imp = importance_cell(tmp / "rf.pcssmodel", [test, test], splits=["test", "test"], n_repeats=2,
                          sample_size=200, seed=seed)
    return {"oa": doc["overall_accuracy"], "impurity_first": float(imp["ranked_impurity"][0] == "planarity_r1"),
            "permutation_first": float(imp["ranked_permutation"][0] == "planarity_r1")}


@case("forest_importance", {"impurity_first": (0.5, ">"), "permutation_first": (0.5, ">")},
      "a ranking by chance puts the informative column first 1 time in 3")
def forest_importance(seed: int) -> dict:
    """tests/classic/test_importance.py: only column 1 carries the class."""
    import numpy as np
    from pcss.classic import build_classifier, fit_model
    from pcss.classic import forest_importance as importance

    rng = np.random.default_rng(1 + seed)
    X = rng.normal(size=(800, 3)).astype(np.float32)
    y = (X[:, 1] > 0).astype(int) + (X[:, 1] > 1).astype(int)
    model = build_classifier("rf", {"n_estimators": 20}, seed=seed)
    fit_model(model, X[:600], y[:600])
    cols = ["planarity_r1", "verticality_r1", "height"]
    imp = importance(model, cols, X[600:], y[600:], n_repeats=3, sample_size=150, seed=seed)
    return {"impurity_first": float(imp["ranked_impurity"][0] == "verticality_r1"),
            "permutation_first": float(imp["ranked_permutation"][0] == "verticality_r1")}


@case("train_loop", {"loss_ratio": (0.7, "<"), "accuracy_over_majority": (0.2, ">"), "best_val_miou": (0.5, ">")},
      "untrained: loss ratio 1, accuracy at most the majority class's (0.34-0.37 of the test pixels)")
def train_loop(seed: int) -> dict:
    """tests/train/test_loop.py: the tiny conv net on the banded images, 6 epochs."""
    import tempfile

    import numpy as np
    import torch
    from pcss.train import TrainConfig, fit, holdout, load_weights, predict_logits

    conftest, loop = test_module("train/conftest.py"), test_module("train/test_loop.py")
    data, test = conftest.Bands(64, seed=1 + seed), conftest.Bands(16, seed=2 + seed)
    train_part, val_part = holdout(data, 0.25, seed=seed)
    config = TrainConfig(**{**loop.FAST, "seed": 3 + seed, "epochs": 6, "threads": torch.get_num_threads()})
    history = fit(conftest.make_net(seed), train_part, val_part, loss=loop.ce, config=config,
                  workdir=Path(tempfile.mkdtemp()), n_classes=loop.N_CLASSES, progress=False)
    model = conftest.make_net(seed)
    model.load_state_dict(load_weights(history.best_weights)[0])
    logits = torch.cat(list(predict_logits(model, test, batch_size=5, device="cpu")))
    counted = test.y != -1
    accuracy = (logits.argmax(1)[counted] == test.y[counted]).float().mean().item()
    majority = np.bincount(test.y[counted].numpy()).max() / counted.sum().item()
    return {"loss_ratio": history.train_losses[-1] / history.train_losses[0],
            "accuracy_over_majority": accuracy - majority, "best_val_miou": history.best_val_miou,
            "majority": majority}


@case("range_tiny_training", {f"{n}": (0.8, "<") for n in
                              ("unet", "segnet", "segunet3d", "squeezesegv2", "pointseg", "salsanext")},
      "untrained: ratio 1 (the loss does not move)")
def range_tiny_training(seed: int) -> dict:
    """tests/range/test_networks.py: the lowest loss of 40 Adam steps over the first, each network."""
    m = test_module("range/test_networks.py")
    out = {}
    for name in m.NAMES:
        losses = m.train(m.small(name, n_classes=3, base=m.TINY_BASE, seed=seed), steps=m.STEPS, data_seed=seed)
        out[name] = min(losses) / losses[0]
    return out


_FRAMES: dict = {}


@case("range_stage", {"loss_ratio": (0.8, "<"), "oa_over_majority": (0.1, ">")},
      "untrained: loss ratio 1, OA about the majority class's share")
def range_stage(seed: int) -> dict:
    """tests/range/test_stage.py: U-Net, 16 epochs on the tiny frames, evaluated on the test frames."""
    import json
    import tempfile

    import numpy as np
    from pcss.range.evaluation import evaluate_network
    from pcss.range.training import train_network

    stage = test_module("range/test_stage.py")
    if "images" not in _FRAMES:
        tmp = Path(tempfile.mkdtemp())
        frames = test_module("range/conftest.py").make_tiny_frames(tmp / "frames")
        _FRAMES["images"] = stage.make_images(frames, tmp / "images")
    images, out = _FRAMES["images"], Path(tempfile.mkdtemp())
    settings = stage._settings()
    settings["training"] = {**settings["training"], "seed": 1 + seed}
    settings["seed"] = 1 + seed
    train_network([images["train"]], None, out / "unet.safetensors", settings, checkpoints=out / "ck",
                  dataset="synthetic_frames", progress=False)
    losses = [e["train_loss"] for e in json.loads((out / "unet.history.json").read_text())["epochs"]]
    doc = evaluate_network(out / "unet.safetensors", images["test"], out / "m.json", out / "f.npz",
                           {"postprocess": stage.KNN, "network_label": "U-Net", "figure_frames": 1},
                           split="test", dataset="synthetic_frames", progress=False)
    support = np.array([doc["per_class"][c]["support"] for c in doc["class_names"]])
    return {"loss_ratio": losses[-1] / losses[0], "majority": support.max() / support.sum(),
            "oa_over_majority": doc["overall_accuracy"] - support.max() / support.sum()}


@case("real_frames", {"pixel_miou": (0.75, ">"), "point_plain": (0.3, ">"), "point_knn": (0.3, ">")},
      "untrained: pixel mIoU about 1 / classes present")
def real_frames(seed: int) -> dict:
    """tests/range/test_real_frames.py: a reduced U-Net fitting one real frame (both samples)."""
    import tempfile

    m = test_module("range/test_real_frames.py")
    shared = Path(test_module("conftest.py").shared_data_dir())
    out = {}
    for name in sorted(m.FRAMES):
        key = ("frame", name)
        if key not in _FRAMES:
            _FRAMES[key] = m._frame(shared, name)
        got = m.fit_frame(*_FRAMES[key], Path(tempfile.mkdtemp()), seed=seed)
        out.update({f"{name}:{k}": v for k, v in got.items() if k != "seconds"})
    return out


@case("randlanet_steps", {"loss_ratio": (0.5, "<")}, "untrained: ratio 1")
def randlanet_steps(seed: int) -> dict:
    """tests/points/test_randlanet.py: 25 Adam steps fitting the halves of a cloud."""
    losses = test_module("points/test_randlanet.py").fit_halves(seed)
    return {"loss_ratio": losses[-1] / losses[0]}


@case("points_stage", {"loss_ratio": (0.7, "<"), "oa_over_majority": (0.1, ">")},
      "untrained: loss ratio 1, OA the majority class's share (0.6)")
def points_stage(seed: int) -> dict:
    """tests/points/test_stage.py: RandLA-Net in the points stage on the small street."""
    import json
    import tempfile

    import numpy as np
    from pcss.points.jobs import evaluate_randlanet, train_randlanet

    m = test_module("points/test_stage.py")
    tmp = Path(tempfile.mkdtemp())
    splits = {"train": m.write_split(tmp, "train", 12_000, seed), "test": m.write_split(tmp, "test", 6_000, 10 + seed)}
    settings = m.settings()
    settings["training"] = {**settings["training"], "seed": 3 + seed}
    settings["seed"] = 3 + seed
    train_randlanet([splits["train"]], tmp / "randlanet.safetensors", settings, checkpoints=tmp / "ck",
                    dataset="street", progress=False)
    losses = [e["train_loss"] for e in json.loads((tmp / "randlanet.history.json").read_text())["epochs"]]
    doc = evaluate_randlanet(tmp / "randlanet.safetensors", splits["test"], tmp / "m.json", tmp / "r.npz",
                             split="test", dataset="street", device="cpu", progress=False)
    support = np.array([doc["per_class"][c]["support"] for c in m.CLASSES])
    return {"loss_ratio": losses[-1] / losses[0], "majority": support.max() / support.sum(),
            "oa_over_majority": doc["overall_accuracy"] - support.max() / support.sum()}


@case("predict_points", {"agreement": (0.9, ">")}, "majority class (ground) 0.6 of the street")
def predict_points(seed: int) -> dict:
    """tests/cli/test_predict_points.py: pcss predict with a RandLA-Net trained on two streets."""
    import tempfile

    import laspy
    import numpy as np
    from pcss.cli import main

    m = test_module("cli/test_predict_points.py")
    tmp = Path(tempfile.mkdtemp())
    model = m.train_street_model(tmp, seed=3 + seed)
    xyz, rgb, kind = m.street(6000, 7)
    xyz = xyz + np.array(m.OFFSET)
    xyz[-1] = [xyz[:, 0].max() + 50, 100.0, 20.0]
    source = m.write_las(tmp / "street.las", xyz, kind, rgb)
    assert main(["predict", str(model), str(source), str(tmp / "out.las"), "--threads", "1", "--device", "cpu"]) == 0
    predicted = np.asarray(laspy.read(tmp / "out.las").classification)
    return {"agreement": float((predicted[:-1] == kind[:-1]).mean()), "majority": float(np.mean(kind == 0))}


@case("selection_separation", {"ig": (0.0, ">"), "chi2": (0.0, ">"), "relieff": (0.0, ">"), "rf": (0.0, ">")},
      "a scorer blind to the class: the gap is as often negative as positive")
def selection_separation(seed: int) -> dict:
    """tests/selection/test_scorers.py: the lowest informative score minus the highest noise score."""
    from pcss.selection import score

    conftest, m = test_module("selection/conftest.py"), test_module("selection/test_scorers.py")
    table, y = conftest.make_table(6000, seed=seed)
    settings = {k: {**v, "seed": v["seed"] + seed} if "seed" in v else v for k, v in m.SETTINGS.items()}
    out = {}
    for method, result in score(table, y, list(m.SETTINGS), settings).items():
        s = result.scores
        out[method] = min(s[f] for f in conftest.INFORMATIVE) - max(s[f] for f in conftest.NOISE)
    return out


@case("relieff_agreement", {"rho_skrebate": (0.9, ">"), "rho_sampled": (0.9, ">"),
                            "same_top3_skrebate": (0.5, ">"), "same_top3_sampled": (0.5, ">")},
      "unrelated rankings of 6 features: rho about 0 (sd 0.45); the informative three on top 1 time in 20")
def relieff_agreement(seed: int) -> dict:
    """tests/selection/test_against_references.py: ReliefF against skrebate, sampled against full.
    The rhos were the old assertions; same_top3_* is the property the tests assert now."""
    import numpy as np
    import skrebate
    from pcss.selection import relieff
    from scipy.stats import spearmanr

    conftest, m = test_module("selection/conftest.py"), test_module("selection/test_against_references.py")
    table, y = conftest.make_table(400, n_classes=3, seed=7 + seed)
    X = np.column_stack([table.column(c).to_numpy() for c in table.column_names]).astype(np.float64)
    theirs = skrebate.ReliefF(n_neighbors=10, n_features_to_select=X.shape[1]).fit(X, y).feature_importances_
    ours = relieff(table, y, neighbours=10, samples=None).scores
    names = table.column_names
    big, y2 = conftest.make_table(4000, n_classes=3, seed=2 + seed)
    full, sampled = relieff(big, y2, samples=None).scores, relieff(big, y2, samples=800, seed=1 + seed).scores
    return {"rho_skrebate": spearmanr([ours[c] for c in names], theirs).statistic,
            "rho_sampled": spearmanr([full[c] for c in names], [sampled[c] for c in names]).statistic,
            "same_top3_skrebate": float(m.same_informative_ranking(ours, dict(zip(names, theirs)), conftest.INFORMATIVE)),
            "same_top3_sampled": float(m.same_informative_ranking(full, sampled, conftest.INFORMATIVE))}


_AUTZEN: dict = {}


@case("autzen_rf", {"oa": (0.88, ">"), "oa_over_majority": (0.35, ">")},
      "the training majority class: 0.48-0.56 of the test points")
def autzen_rf(seed: int) -> dict:
    """tests/classic/test_autzen_real.py: RF, 30 trees, the best of R1-R3 east of the cut."""
    import numpy as np
    from pcss.classic import build_classifier, fit_model, point_set, predict, training_set

    m = test_module("classic/test_autzen_real.py")
    if "data" not in _AUTZEN:
        _AUTZEN["data"] = m.load_autzen(Path(test_module("conftest.py").shared_data_dir()))
    features, train_tile, test_tile, _ = _AUTZEN["data"]
    results = {}
    for scale in ("r1", "r1.5", "r2", "r3"):
        train = training_set([features], [train_tile], scale, size=20_000, seed=seed)
        test = point_set([features], [test_tile], scale)
        model = build_classifier("rf", {"n_estimators": 30}, threads=2, seed=seed)
        fit_model(model, train.X, train.y, threads=2)
        pred, _ = predict(model, test.X, threads=2)
        results[scale] = (float(np.mean(pred == test.y)), float(np.mean(test.y == np.bincount(train.y).argmax())))
    oa, baseline = max(results.values())
    return {"oa": oa, "oa_over_majority": oa - baseline, "majority": baseline}


@case("own_data_rf", {"oa": (0.65, ">")}, "majority class about 0.55 of both test areas")
def own_data_rf(seed: int) -> dict:
    """tests/workflow/test_own_data.py: RF (50 trees, 20,000 points) at R2 on both test areas of
    the guide's scene (the workflow's train and evaluate steps, in process)."""
    import tempfile

    import numpy as np
    from pcss.classic.jobs import evaluate_cell, train_cell

    key = ("own", seed // 3)
    if key not in _SCENES:
        # the guide's scene is the classic conftest's scene, at the guide's support
        conftest = test_module("classic/conftest.py")
        out = Path(tempfile.mkdtemp())
        _, names, train, test1 = conftest.make_als_scene(out, 3 + seed // 3, support="r2")
        areas = [area[1:3] for area in (train, test1, conftest.scene_area(out, "test_area2", "r2"))]
        _SCENES[key] = (out, names, areas)
    out, names, (train, *tests) = _SCENES[key]
    model = Path(tempfile.mkdtemp()) / "rf.pcssmodel"
    train_cell([train[0]], [train[1]], "r2", "rf", {"n_estimators": 50}, names, model_path=model,
               sample=20_000, seed=seed % 3, threads=2, run={"dataset": "my_survey"})
    doc = evaluate_cell(model, [t[0] for t in tests], [t[1] for t in tests], split="test")
    truth = np.concatenate([t[1].column("class").to_numpy() for t in tests])
    return {"oa": doc["overall_accuracy"], "majority": float(np.bincount(truth[truth >= 0]).max() / (truth >= 0).sum())}


DEMO_NETWORKS = ("unet", "segnet", "segunet3d", "squeezesegv2", "pointseg", "salsanext")
DEMO_SUBSETS = ("D1", "D3", "D9")
_DEMO: dict = {}


@case("demo_deep", {f"{n}_over_majority": (0.1, ">") for n in DEMO_NETWORKS + DEMO_SUBSETS},
      "majority class: 0.33 of the test frames' points (range), 0.39 of the street's (points)")
def demo_deep(seed: int) -> dict:
    """tests/workflow/test_demo.py's deep floors: the demo's own six range trainings and three
    RandLA-Net subsets (config/config.yaml as shipped, the training seed and threads varied),
    run by snakemake in one work folder whose data stays (only the trainings rerun)."""
    return _demo_over_majority(seed, {
        **{n: f"results/range/metrics/synthetic_frames/test/w512-m50-features/{n}.json" for n in DEMO_NETWORKS},
        **{s: f"results/points/metrics/synthetic_mls/test/{s}/randlanet.json" for s in DEMO_SUBSETS}})


@case("demo_spg", {f"spg_{s}_over_majority": (0.1, ">") for s in DEMO_SUBSETS},
      "majority class: 0.39 of the street's test points")
def demo_spg(seed: int) -> dict:
    """tests/workflow/test_demo.py's Superpoint Graph floors: the demo's three SPG subsets, the
    training seed and threads varied (the partition and graphs stay: they do not depend on them)."""
    return _demo_over_majority(seed, {f"spg_{s}": f"results/points/metrics/synthetic_mls/test/{s}/spg.json"
                                      for s in DEMO_SUBSETS})


def _demo_over_majority(seed: int, metrics: dict[str, str]) -> dict:
    """OA minus the majority share of each metrics document, after snakemake made them in the
    demo's work folder with training seed 1000 + ``seed`` (every torch training of the demo)."""
    import json
    import os
    import shutil
    import subprocess
    import tempfile

    import torch
    import yaml

    threads = torch.get_num_threads()
    if "dir" not in _DEMO:   # PCSS_DEMO_DIR: a folder to reuse (its data stay; only trainings rerun)
        _DEMO["dir"] = Path(os.environ.get("PCSS_DEMO_DIR") or tempfile.mkdtemp(prefix="demo_deep_"))
        _DEMO["dir"].mkdir(parents=True, exist_ok=True)
    work = _DEMO["dir"]
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    trainings = [config["range"], config["points"], *([config["points"]["networks"]["spg"]]
                                                      if "spg" in config["points"]["networks"] else [])]
    for training in trainings:
        training.setdefault("training", {})["seed"] = 1000 + seed
    for stage in ("range", "points"):
        config[stage]["threads"] = threads
    (work / "config.yaml").write_text(yaml.safe_dump(config))
    for stage in ("range", "points"):   # a checkpoint of another seed is refused, not resumed
        shutil.rmtree(work / "results" / stage / "checkpoints", ignore_errors=True)
    cmd = [sys.executable, "-m", "snakemake", "--quiet", "all", "-s", str(REPO / "Snakefile"), "--directory", str(work),
           "--configfile", str(work / "config.yaml"), "--cores", "2", *metrics.values()]
    env = {k: v for k, v in os.environ.items() if not k.startswith("PCSS_")}
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"demo: snakemake failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    got = {}
    for name, rel in metrics.items():
        doc = json.loads((work / rel).read_text())
        support = [doc["per_class"][c]["support"] for c in doc["class_names"]]
        got[f"{name}_over_majority"] = doc["overall_accuracy"] - max(support) / sum(support)
    return got


# --- the report -------------------------------------------------------------------------------

def measure(case: Case, seeds: int, threads: list[int]) -> dict[str, list[float]]:
    values: dict[str, list[float]] = {}
    for n in threads:
        set_threads(n)
        for seed in range(seeds):
            start = time.perf_counter()
            got = case.run(seed)
            print(f"  {case.name} threads {n} seed {seed}: " + ", ".join(f"{k} {v:.4f}" for k, v in got.items())
                  + f" ({time.perf_counter() - start:.1f} s)", flush=True)
            for k, v in got.items():
                values.setdefault(k, []).append(float(v))
    return values


def report(case: Case, values: dict[str, list[float]]) -> None:
    print(f"{case.name}: trivial model: {case.trivial}")
    for key, vals in values.items():
        mean, sd = statistics.mean(vals), statistics.stdev(vals) if len(vals) > 1 else 0.0
        line = f"  {key}: {mean:.4f} +- {sd:.4f} ({min(vals):.4f}-{max(vals):.4f}, n {len(vals)})"
        asserted = case.thresholds.get(key) or case.thresholds.get(key.split(":")[-1])   # "sample:value"
        if asserted:
            limit, op = asserted
            margin = (mean - limit) if op == ">" else (limit - mean)
            line += f"; asserted {op} {limit}: {margin / sd:.1f} sd away" if sd > 0 else f"; asserted {op} {limit}: no spread"
            if min(vals) <= limit if op == ">" else max(vals) >= limit:
                line += "  FAILS for some seed"
        print(line, flush=True)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cases", nargs="*", metavar="CASE", help=f"cases to run (default: all): {', '.join(CASES)}")
    parser.add_argument("--seeds", type=int, default=6, help="seeds per thread count (default 6)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args(argv)
    unknown = sorted(set(args.cases) - set(CASES))
    if unknown:
        parser.error(f"unknown case(s) {unknown}; known: {', '.join(CASES)}")
    for name in args.cases or CASES:
        report(CASES[name], measure(CASES[name], args.seeds, args.threads))


if __name__ == "__main__":
    main()
