"""`pushlab bench mpc --quick`: both solvers on the same problems agree, and each figure is reported."""

from __future__ import annotations

from workers.executor.bench import run


def test_the_mpc_benchmark_reports_osqp_and_slsqp_on_the_same_problems():
    rows = run(quick=True)
    by_settings = {row.get("settings", row["bench"]): row for row in rows}
    osqp = by_settings["mpc.osqp"]
    assert osqp["solves"] == 20 and osqp["solver_ms"]["median"] <= osqp["wall_ms_including_update"]["median"]
    slsqp = [row for row in rows if row["bench"] == "mpc.slsqp"]
    assert len(slsqp) == 3 and all(row["osqp_speedup_median"] > 1 for row in slsqp)
    converged = next(row for row in slsqp if row["settings"].startswith("converged"))
    assert converged["max_first_control_difference_mps"] < 1e-3  # the same optimum
    numeric = next(row for row in slsqp if "finite-difference" in row["settings"])
    original = next(row for row in slsqp if row["settings"].startswith("original ("))
    assert numeric["wall_ms"]["median"] > original["wall_ms"]["median"]  # what the analytic Jacobians buy
    assert by_settings["mpc.latency"]["ms"]["median"] > 0
