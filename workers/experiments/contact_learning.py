"""`pushlab eval contact-learning LOGS`: the offline validation of ch. 4.3 on recorded pushes, with lasting results.

Reads the pushes of ``pushlab run collect-contacts`` from its MCAP logs and writes to
``datasets/results/contact-learning/``: Table 8 (straight pushes) beside the thesis's, trained and judged on the
scores as the robot tracked them and, a second table, on the scores from truth; the same for rotate pushes (no
thesis values: the thesis gives none); the pushes per object; how far the tracked scores are from the true ones;
Figures 36 and 40 (the observed scores around each object), 37 and 41 (the scores predicted by the model trained
without the object); and, apart, a search around the thesis's parameters.
"""

from __future__ import annotations

import time
from pathlib import Path

from schemas.learning import ROTATE, STRAIGHT
from workers.experiments.results import Table, write_results
from workers.learners.contact.dataset import DEFAULT_WHERE, examples_from_logs
from workers.learners.contact.validation import (parameter_search, per_object_counts, score_map, table_8, thesis_rows,
                                                 tracking_cost)


# per kind: the observed scores' figure and the predicted scores' figure (file, title)
_SCORE_MAPS = {
    STRAIGHT: (("figure36.png", "Figure 36: observed push-stability scores (eq. 14, as tracked) at each push's "
                                "contact, object frame"),
               ("figure37.png", "Figure 37: predicted push-stability scores, model trained without the object "
                                "(best circled)")),
    ROTATE: (("figure40.png", "Figure 40: observed rotate scores (net turn, as tracked) at each push's contact"),
             ("figure41.png", "Figure 41: predicted rotate scores, model trained without the object (best "
                              "circled)")),
}


def evaluate_contact_learning(paths: list[str | Path], results: Path, out: Path,
                              where: dict[str, str] | None = DEFAULT_WHERE,
                              objects: list[str] | None = None) -> list[Table]:
    """Runs the validation (see the module docstring) for each push kind the logs hold; returns its tables.

    ``objects``: the objects left out in turn (the tables' columns and the figures' panels; default every object in
    the logs); the pushes of every other object in the logs are trained on in each fold all the same."""
    started = time.monotonic()
    examples = examples_from_logs(paths, where)
    if not examples:
        raise ValueError(f"no contact pushes in {', '.join(map(str, paths))} (run pushlab run collect-contacts)")
    read_s = time.monotonic() - started
    kinds = {e.kind for e in examples}
    out.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    tables: list[Table] = []
    for kind in (STRAIGHT, ROTATE):
        if kind in kinds:
            for (name, title), predicted in zip(_SCORE_MAPS[kind], (False, True)):
                figures.append(out / name)
                score_map(examples, figures[-1], kind, title, predicted=predicted, objects=objects)
    if STRAIGHT in kinds:
        planning_note = ("Planning rows: the score observed (cm) at the held-out pushes the SVR ranks 1st, 2nd, 3rd, "
                         "at a random one (the mean), the best there was, and nearest the major and minor axes; `mean "
                         "in truth`: the same pushes' scores from truth. A push the monitor stopped early (`stopped "
                         "early`) scores as the worst tenth of those that ran their 5 s, in training and here.")
        tables += [
            Table("table8", "Table 8: leave-one-object-out, straight pushes, scores as tracked",
                  table_8(examples, objects=objects),
                  ["L1 rows: mean absolute error of the predicted log score (the thesis's units). " + planning_note,
                   "`thesis mean`: Table 8's mean column (the thesis's per-object values are in `table8_thesis`)."]),
            Table("table8_truth", "Table 8 trained and judged on the scores from truth",
                  table_8(examples, score="true", objects=objects),
                  ["What the tracking noise costs the learning: compare with the table above (the thesis could not "
                   "measure this)."]),
        ]
    if ROTATE in kinds:
        tables += [
            Table("rotate", "Leave-one-object-out, rotate pushes, scores as tracked (planning rows: net turn, rad; "
                  "higher is better)", table_8(examples, ROTATE, objects=objects)),
            Table("rotate_truth", "Rotate pushes, on the scores from truth",
                  table_8(examples, ROTATE, score="true", objects=objects)),
        ]
    tables += [
        Table("table8_thesis", "The thesis's Table 8", thesis_rows()),
        Table("pushes", "Pushes per object and kind", per_object_counts(examples),
              ["The thesis: 163 straight pushes (19-43 per object), 341 rotate pushes (50-87 per object)."]),
        Table("tracking", "Tracked vs true scores", tracking_cost(examples)),
    ]
    if STRAIGHT in kinds:
        tables.append(Table("search_straight", "Leave-one-object-out search around the thesis's parameters, "
                            "straight pushes (the ten best by L1)",
                            parameter_search(examples, STRAIGHT, objects=objects)[:10],
                            ["Reported apart: Table 8 uses the thesis's values. `mean 1st predicted`: cm, the score "
                             "at the push the SVR ranks first, averaged over the held-out objects."]))
    if ROTATE in kinds:
        tables.append(Table("search_rotate", "The same search, rotate pushes (the ten best by L1)",
                            parameter_search(examples, ROTATE, objects=objects)[:10],
                            ["`mean 1st predicted`: rad of turn (higher is better)."]))
    # the commit each push ran at, from its episode's labels (logs from before the label name none: `unrecorded`)
    rows = [{"object": e.object, "seed": int(e.labels.get("seed", 0)), "outcome": e.labels.get("outcome", ""),
             "commit": e.labels.get("commit", "")} for e in examples]
    every_object = sorted({e.object for e in examples})
    evaluated = sorted(set(objects)) if objects is not None else every_object
    summary = (f"{len(examples)} pushes read from the logs in {read_s:.0f} s; the validation fits "
               f"{4 * len(evaluated)} SVRs per table.")
    if evaluated != every_object:
        summary += (f" Left out in turn: {', '.join(evaluated)}; trained on in every fold as well: "
                    f"{', '.join(sorted(set(every_object) - set(evaluated)))}.")
    missing = [kind for kind in (STRAIGHT, ROTATE) if kind not in kinds]
    if missing:
        summary += f" The logs hold no {' or '.join(missing)} pushes: their tables and figures are left out."
    write_results(results, "contact-learning", tables, figures, rows, summary)
    return tables
