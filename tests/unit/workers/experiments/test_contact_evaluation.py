"""`pushlab eval perception --contact` on one rendered push: every proxy measured on the same frames, per phase,
written as CSV, PNG and results to keep; the registered model is nearer the truth in contact than the centroid."""

from __future__ import annotations

import csv

from workers.experiments.contact_evaluation import PHASES, evaluate_contact, format_table
from workers.tracker.proxies import proxy_names


def test_one_push_gives_every_proxy_in_every_phase(tmp_path):
    rows = evaluate_contact(["food_box"], tmp_path / "out", primitives=("overhead_push",), results=tmp_path / "kept")
    assert {(r.proxy, r.phase) for r in rows} == {(p, phase) for p in proxy_names() for phase in PHASES}
    by = {(r.proxy, r.phase): r for r in rows}
    assert all(r.frames > 0 and r.detected_fraction > 0.9 for r in rows)
    assert by[("registered_model", "contact")].median_m < by[("centroid", "contact")].median_m
    assert by[("registered_model", "contact")].heading_median_deg is not None  # a food box has a heading
    assert by[("centroid", "contact")].heading_median_deg is None  # a centroid has none
    with open(tmp_path / "out" / "contact_eval.csv") as handle:
        assert len(list(csv.DictReader(handle))) == len(rows)
    assert (tmp_path / "out" / "contact_eval.png").stat().st_size > 10_000
    assert "registered_model   contact" in format_table(rows)
    assert "## Every proxy per phase" in (tmp_path / "kept" / "README.md").read_text()
