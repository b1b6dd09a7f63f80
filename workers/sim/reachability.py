"""Where each arm can put its hand over the table: a reachability map, as a grid and as a PNG.

A cell is reachable when the arm has joint positions inside its limits that put the gripper tool frame at the cell
centre, ``height_above_table_m`` over the table, fingers pointing forward and pitched ``pitch_rad`` down (the
posture of a fingertip push). Seeds: the neighbouring cell's solution first, then a few fixed arm poses.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sapien

from workers.sim.robot import ik_seeds
from workers.geometry import wxyz_from_rpy
from workers.sim.scene import SimScene

@dataclass
class ReachabilityMap:
    """Which table cells one arm reaches.

    Attributes:
        side: ``l`` or ``r``.
        xs: Cell centres along x, metres.
        ys: Cell centres along y, metres.
        reachable: (len(ys), len(xs)) bool.
    """

    side: str
    xs: np.ndarray
    ys: np.ndarray
    reachable: np.ndarray

    @property
    def fraction(self) -> float:
        """Fraction of the table cells reached."""
        return float(self.reachable.mean())


def reachability_map(world: SimScene, side: str, cell_m: float = 0.05, height_above_table_m: float = 0.04,
                     pitch_rad: float = 0.2) -> ReachabilityMap:
    """The map of ``side`` over the whole table top of ``world``."""
    config = world.config
    xs = np.arange(config.table_front_x_m + cell_m / 2, config.table_front_x_m + config.table_depth_m, cell_m)
    ys = np.arange(-config.table_width_m / 2 + cell_m / 2, config.table_width_m / 2, cell_m)
    reachable = np.zeros((len(ys), len(xs)), dtype=bool)
    orientation = wxyz_from_rpy((0.0, pitch_rad, 0.0))
    fixed = ik_seeds(side)
    for j, x in enumerate(xs):
        previous = None
        for i, y in enumerate(ys):
            target = sapien.Pose([x, y, config.table_height_m + height_above_table_m], orientation)
            solution = world.robot.arm_ik(side, target, ([previous] if previous is not None else []) + fixed)
            reachable[i, j] = solution is not None
            previous = solution if solution is not None else previous
    return ReachabilityMap(side, xs, ys, reachable)


def save_reachability_png(maps: list[ReachabilityMap], world: SimScene, path: Path) -> Path:
    """Draws the maps side by side, table and robot base outlined, fractions in the titles; returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    config = world.config
    figure, axes = plt.subplots(1, len(maps), figsize=(5.5 * len(maps), 5.5), squeeze=False)
    for axis, reach in zip(axes[0], maps):
        step = reach.xs[1] - reach.xs[0]
        extent = (reach.ys[0] - step / 2, reach.ys[-1] + step / 2, reach.xs[0] - step / 2, reach.xs[-1] + step / 2)
        axis.imshow(reach.reachable.T, origin="lower", extent=extent, cmap="Greens", vmin=0, vmax=1.3, aspect="equal")
        axis.add_patch(plt.Rectangle((-0.334, -0.334), 0.668, 0.668, fill=False, color="k", lw=1.5))
        axis.text(0, 0, "PR2 base", ha="center", va="center", fontsize=9)
        axis.set_xlim(config.table_width_m / 2 + 0.05, -config.table_width_m / 2 - 0.05)  # robot's left on the left
        axis.set_ylim(-0.4, config.table_front_x_m + config.table_depth_m + 0.05)
        axis.set_xlabel("y (m, robot's left is positive)")
        axis.set_ylabel("x (m, forward)")
        name = {"l": "left", "r": "right"}[reach.side]
        axis.set_title(f"{name} arm: {reach.fraction:.0%} of the table reachable")
    figure.suptitle(f"PR2 reachability over the table (torso {config.torso_m:.2f} m, table {config.table_height_m:.2f} m)")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
