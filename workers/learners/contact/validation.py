"""Offline validation of the contact learner (ch. 4.3): leave one object out, Table 8, Figures 36, 37, 40, 41.

For each object, every regressor is trained on the other objects' pushes and predicts the held-out object's:

* **L1 regression error** of the log score (kernel SVR with the thesis's parameters; ridge regression; boosting
  stumps, scikit-learn's gradient boosting of depth-1 trees; the training mean);
* **planning error** (straight pushes): the score observed at the held-out pushes the SVR ranks 1st, 2nd and 3rd
  (the error the robot would have had pushing there), beside a random push (the mean over the object's pushes),
  the best push there was, and the push nearest the footprint's major and minor axis (the push line, which runs
  through the centroid, closest to that axis's direction);
* for rotate pushes, the same with the net turn (higher is better; the table's planning rows are turns).

`parameter_search` is a leave-one-object-out search around the thesis's parameters, reported apart from Table 8
(which uses the thesis's values). The robot's numbers are from the recorded track. ``score="true"`` trains and judges on the scores from truth
instead: the difference between the two tables is what tracking noise costs the learning, which the thesis could
not measure.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import msgspec
import numpy as np
from sklearn.ensemble import GradientBoostingRegressor
from sklearn.linear_model import Ridge

from schemas.learning import HIGHER_IS_BETTER, ROTATE, STRAIGHT
from workers.executor.contacts import SAMPLE_SPACING_M
from workers.geometry import resample_closed_polyline
from workers.learners.contact.dataset import ContactExample
from workers.learners.contact.features import contact_features
from workers.learners.contact.learner import scores_of, train, training_set
from workers.learners.contact.model import THESIS_PARAMS, ContactModel
from workers.learners.contact.scores import log_target

# Table 8 of the thesis: row -> (mean, camcorder, food box, large brush, small brush, soap box, toothpaste)
THESIS_OBJECTS = ("camcorder", "food_box", "large_brush", "small_brush", "soap_box", "toothpaste")
THESIS_TABLE_8 = {
    "Kernel SVR (L1, log)": (0.720, 0.795, 0.436, 0.714, 0.569, 1.090, 0.717),
    "Ridge regression (L1, log)": (0.744, 0.765, 0.494, 0.749, 0.648, 1.037, 0.771),
    "Boosting stumps (L1, log)": (0.756, 0.691, 0.602, 0.704, 0.719, 1.060, 0.762),
    "Training mean (L1, log)": (0.823, 0.781, 0.739, 0.793, 0.636, 1.137, 0.853),
    "1st predicted location": (0.347, 0.36, 0.14, 0.61, 0.50, 0.21, 0.26),
    "2nd predicted location": (0.478, 0.64, 0.49, 0.21, 0.96, 0.17, 0.40),
    "3rd predicted location": (0.538, 1.66, 0.10, 0.13, 1.04, 0.12, 0.18),
    "Random location": (1.370, 1.56, 1.30, 1.62, 1.48, 1.31, 0.95),
    "Major axis location": (1.355, 2.16, 1.76, 1.95, 1.64, 0.44, 0.18),
    "Minor axis location": (0.687, 1.51, 0.52, 0.35, 0.34, 1.14, 0.26),
}
REGRESSION_ROWS = tuple(list(THESIS_TABLE_8)[:4])
PLANNING_ROWS = ("1st predicted location", "2nd predicted location", "3rd predicted location", "Random location",
                 "Best possible location", "Major axis location", "Minor axis location")


def _axis_alignment(example: ContactExample) -> float:
    """|cos| of the angle between the push line (contact to centroid) and the footprint's major axis, from the
    outline's principal direction."""
    boundary = example.boundary - example.boundary.mean(axis=0)
    _, vectors = np.linalg.eigh(boundary.T @ boundary)
    major = vectors[:, -1]
    push = example.centroid - example.contact
    return float(abs(push @ major) / max(np.linalg.norm(push), 1e-12))


def held_out_names(examples: list[ContactExample], kind: str, objects: list[str] | None = None) -> list[str]:
    """The objects left out in turn (the tables' columns): every object with ``kind`` pushes, or those of
    ``objects`` (each must have some). Every other object's pushes are still trained on in each fold, so objects
    outside the evaluated ones can add training data."""
    present = sorted({e.object for e in examples if e.kind == kind})
    if objects is None:
        return present
    missing = sorted(set(objects) - set(present))
    if missing:
        raise ValueError(f"no {kind} pushes of {', '.join(missing)} in the logs (they hold {', '.join(present)})")
    return sorted(set(objects))


def held_out(examples: list[ContactExample], kind: str, name: str, score: str = "tracked",
             stopped_early: str = "penalised") -> dict:
    """One object's leave-one-out results: the regressors' L1 errors and the planning picks' scores (a held-out push
    stopped early scored as `workers.learners.contact.learner.scores_of` scores it, among its object's pushes)."""
    train_set = [e for e in examples if e.kind == kind and e.object != name]
    x_train, y_train, _ = training_set(train_set, kind, score, stopped_early)
    x_test, y_test, test_set = training_set([e for e in examples if e.object == name], kind, score, stopped_early)
    svr = train(train_set, kind, score=score, stopped_early=stopped_early)
    predictions = {
        "Kernel SVR (L1, log)": svr.predict_log(x_test),
        "Ridge regression (L1, log)": Ridge(alpha=1.0).fit(x_train, y_train).predict(x_test),
        "Boosting stumps (L1, log)": GradientBoostingRegressor(max_depth=1, n_estimators=100, random_state=0)
        .fit(x_train, y_train).predict(x_test),
        "Training mean (L1, log)": np.full(len(y_test), y_train.mean()),
    }
    result = {row: float(np.mean(np.abs(predicted - y_test))) for row, predicted in predictions.items()}
    observed = scores_of(test_set, kind, score, stopped_early)[1]
    true = scores_of(test_set, kind, "true", stopped_early)[1]
    better_high = HIGHER_IS_BETTER[kind]
    ranked = np.argsort(-predictions["Kernel SVR (L1, log)"] if better_high else predictions["Kernel SVR (L1, log)"],
                        kind="stable")
    alignment = np.array([_axis_alignment(e) for e in test_set])
    picks = {"1st predicted location": ranked[0], "2nd predicted location": ranked[1],
             "3rd predicted location": ranked[2], "Major axis location": int(np.argmax(alignment)),
             "Minor axis location": int(np.argmin(alignment))}
    for row, index in picks.items():
        result[row] = float(observed[index])
        result[f"{row} (true)"] = float(true[index])
    result["Random location"] = float(observed.mean())
    result["Random location (true)"] = float(true.mean())
    result["Best possible location"] = float(observed.max() if better_high else observed.min())
    result["pushes"] = len(test_set)
    result["stopped early"] = sum(not e.ran_to_the_end for e in test_set)
    return result


def table_8(examples: list[ContactExample], kind: str = STRAIGHT, score: str = "tracked",
            stopped_early: str = "penalised", objects: list[str] | None = None) -> list[dict]:
    """Table 8's rows for ``kind`` (scores from ``score``), one column per held-out object (`held_out_names`) and
    the mean, with the thesis's values (straight pushes) beside; planning rows in cm (straight) or radians
    (rotate)."""
    names = held_out_names(examples, kind, objects)
    results = {name: held_out(examples, kind, name, score, stopped_early) for name in names}
    unit = 100.0 if kind == STRAIGHT else 1.0
    rows = []
    for row in REGRESSION_ROWS + PLANNING_ROWS:
        scale = 1.0 if row in REGRESSION_ROWS else unit
        values = {name: results[name][row] * scale for name in names}
        entry = {"metric": row, "mean": float(np.mean(list(values.values()))), **values}
        entry["mean in truth"] = float(np.mean([results[n][f"{row} (true)"] * scale for n in names])) \
            if f"{row} (true)" in results[names[0]] else None
        thesis = THESIS_TABLE_8.get(row) if kind == STRAIGHT else None
        entry["thesis mean"] = thesis[0] if thesis else None
        rows.append(entry)
    for count in ("pushes", "stopped early"):
        rows.append({"metric": count, "mean": float(np.mean([results[n][count] for n in names])),
                     **{n: results[n][count] for n in names}, "mean in truth": None, "thesis mean": None})
    return rows


def parameter_search(examples: list[ContactExample], kind: str = STRAIGHT, score: str = "tracked",
                     grid: dict[str, tuple[float, ...]] | None = None, objects: list[str] | None = None) -> list[dict]:
    """A leave-one-object-out search around the thesis's kernel and SVR parameters for ``kind``: every combination
    of ``grid`` (default: half, the same and twice each gamma and C, and the thesis's epsilon with half and 1.5
    times it), with its mean L1 error of the log score and mean planning score of the 1st predicted push over the
    held-out objects (`held_out_names`); best L1 first, the thesis's combination marked."""
    from itertools import product

    thesis = THESIS_PARAMS[kind]
    grid = grid or {"gamma_local": (thesis.gamma_local / 2, thesis.gamma_local, thesis.gamma_local * 2),
                    "gamma_global": (thesis.gamma_global / 2, thesis.gamma_global, thesis.gamma_global * 2),
                    "C": (thesis.C / 2, thesis.C, thesis.C * 2),
                    "epsilon": (thesis.epsilon / 2, thesis.epsilon, thesis.epsilon * 1.5)}
    names = held_out_names(examples, kind, objects)
    folds = []
    for name in names:
        x_train, y_train, _ = training_set([e for e in examples if e.object != name], kind, score)
        x_test, y_test, test_set = training_set([e for e in examples if e.object == name], kind, score)
        folds.append((x_train, y_train, x_test, y_test, scores_of(test_set, kind, score)[1]))
    unit = 100.0 if kind == STRAIGHT else 1.0
    rows = []
    for values in product(*grid.values()):
        params = msgspec.structs.replace(thesis, **dict(zip(grid, values)))
        errors, planning = [], []
        for x_train, y_train, x_test, y_test, observed in folds:
            predicted = ContactModel.fit(kind, x_train, y_train, params).predict_log(x_test)
            errors.append(float(np.mean(np.abs(predicted - y_test))))
            planning.append(float(observed[np.argmax(predicted) if HIGHER_IS_BETTER[kind] else np.argmin(predicted)]))
        rows.append({**dict(zip(grid, values)), "global_weight": params.global_weight,
                     "mean L1 (log)": float(np.mean(errors)), "mean 1st predicted": float(np.mean(planning)) * unit,
                     "thesis's": params == thesis})
    rows.sort(key=lambda row: row["mean L1 (log)"])
    return rows


def thesis_rows() -> list[dict]:
    """The thesis's Table 8, as rows."""
    return [{"metric": row, **dict(zip(("mean", *THESIS_OBJECTS), values))} for row, values in THESIS_TABLE_8.items()]


def _object_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Robot-frame ``points`` in the object's own frame (its true pose (x, y, yaw))."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    offset = np.asarray(points, dtype=float) - pose[:2]
    return np.column_stack([c * offset[:, 0] + s * offset[:, 1], -s * offset[:, 0] + c * offset[:, 1]])


def _fullest(examples: list[ContactExample]) -> ContactExample:
    """The push whose tracked outline encloses the most area (the most of the object seen)."""
    def area(e):
        x, y = e.boundary[:, 0], e.boundary[:, 1]
        return abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) / 2
    return max(examples, key=area)


def score_map(examples: list[ContactExample], path: Path, kind: str, title: str, predicted: bool,
              score: str = "tracked", objects: list[str] | None = None) -> None:
    """Per object, its outline in its own frame with the scores around it: the observed score at every push's
    contact (Figures 36 and 40; pushes stopped early scored as failures, `scores_of`), or, with ``predicted``, the score the model trained without the object predicts at
    every point of its fullest outline, the best circled (Figures 37 and 41). Green is better. One panel per
    held-out object (`held_out_names`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = held_out_names(examples, kind, objects)
    columns = min(3, len(names))
    rows = int(np.ceil(len(names) / columns))
    figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.8 * rows), squeeze=False)
    colours = "RdYlGn" if HIGHER_IS_BETTER[kind] else "RdYlGn_r"
    unit, unit_name = (100.0, "cm") if kind == STRAIGHT else (1.0, "rad")
    for ax, name in zip(axes.ravel(), names):
        own = [e for e in examples if e.kind == kind and e.object == name]
        shape = _fullest(own)
        outline = _object_frame(shape.boundary, shape.true_pose)
        ax.fill(outline[:, 0], outline[:, 1], color="0.85", zorder=0)
        if predicted:
            model = train([e for e in examples if e.kind == kind and e.object != name], kind, score=score)
            points = resample_closed_polyline(shape.boundary, SAMPLE_SPACING_M)  # the points the executor scores
            values = model.predict(contact_features(shape.boundary, points, shape.centroid)) * unit
            where = _object_frame(points, shape.true_pose)
            best = int(np.argmax(values) if HIGHER_IS_BETTER[kind] else np.argmin(values))
            ax.scatter(*where[best], s=220, facecolors="none", edgecolors="k", linewidths=2, zorder=3)
        else:
            own, observed = scores_of(own, kind, score)
            values = observed * unit
            where = np.array([_object_frame(e.contact[None], e.true_pose)[0] for e in own])
        dots = ax.scatter(where[:, 0], where[:, 1], c=values, cmap=colours, s=28, zorder=2, edgecolors="k",
                          linewidths=0.3)
        figure.colorbar(dots, ax=ax, label=unit_name, shrink=0.8)
        ax.set_title(f"{name} ({len(own)} pushes)", fontsize=9)
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)


def per_object_counts(examples: list[ContactExample]) -> list[dict]:
    """Pushes per object and kind (and how many the monitor stopped early), with the mean score, as measured, as
    tracked and in truth."""
    groups = defaultdict(list)
    for e in examples:
        groups[(e.object, e.kind)].append(e)
    rows = []
    for (name, kind), members in sorted(groups.items()):
        unit = 100.0 if kind == STRAIGHT else 1.0
        rows.append({"object": name, "kind": kind, "pushes": len(members),
                     "stopped early": sum(not m.ran_to_the_end for m in members),
                     "mean score": float(np.mean([m.score for m in members])) * unit,
                     "mean score in truth": float(np.mean([m.true_score for m in members])) * unit,
                     "unit": "cm" if kind == STRAIGHT else "rad"})
    return rows


def tracking_cost(examples: list[ContactExample]) -> list[dict]:
    """How far the tracked scores are from the true ones, per kind, over the pushes that ran their time: the mean
    absolute difference of the log targets (the learner's units) and of the scores."""
    rows = []
    for kind in (STRAIGHT, ROTATE):
        members = [e for e in examples if e.kind == kind and e.ran_to_the_end]
        if not members:
            continue
        logs = np.array([[log_target(e.score, kind), log_target(e.true_score, kind)] for e in members])
        unit = 100.0 if kind == STRAIGHT else 1.0
        rows.append({"kind": kind, "pushes": len(members),
                     "mean |log tracked - log true|": float(np.mean(np.abs(logs[:, 0] - logs[:, 1]))),
                     "mean |tracked - true| score": float(np.mean([abs(e.score - e.true_score) for e in members]))
                     * unit, "unit": "cm" if kind == STRAIGHT else "rad"})
    return rows


__all__ = ["THESIS_TABLE_8", "held_out", "held_out_names", "parameter_search", "per_object_counts", "score_map",
           "table_8", "thesis_rows", "tracking_cost"]
