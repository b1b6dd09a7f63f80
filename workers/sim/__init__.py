"""The SAPIEN PR2 simulator worker.

* `pr2_model`: example-robot-data's PR2 URDF prepared for SAPIEN (Kinect mount, box collisions, unused joints fixed);
* `robot`: loading it into a scene (fixed base, joint drives, self-collision masked, hand Jacobians);
* `cartesian_control`: the Cartesian hand-velocity controller the behaviours command, and straight-line moves;
* `objects`: the object library, one YAML file per object in ``objects/``;
* `scene`: the table in front of the robot, objects spawned, placed and removed, physics stepping;
* `camera`: the head-mounted Kinect (registered colour and depth, range limits, axial noise, self-mask);
* `reachability`: where each arm reaches over the table (limit-respecting IK), as a grid and a PNG;
* `scenarios`: scenes from a seed (objects pushed together until touching, ch. 2.3.2; one object placed, ch. 3.6);
* `arm_commands`: each tick's arm command checked (finite, one kind of motion, in reach) into the arm's motion;
* `worker`: the simulator on the bus (`pushlab sim`): sim clock, lockstep or free-running ticks, arm commands and
  states, ground truth, camera topics, services;
* `bench`: `pushlab bench sim`.

The arm's bus client (`workers.arm.driver`) and the rotations (`workers.geometry`) live outside this package, so
that behaviours use them without the simulator installed.
"""

from workers.worker_registry import Flag, WorkerEntry

WORKERS = (WorkerEntry(
    name="sim", command="sim", help="the PR2 simulator worker",
    worker="workers.sim.worker:Simulator", config="workers.sim.worker:SimulatorConfig", config_name="sim",
    flags=(Flag("--render", "render", dict(action="store_true", default=None, help="render the Kinect (needs Vulkan)")),
           Flag("--free-running", "lockstep",
                dict(action="store_true", help="pace by the wall clock instead of lockstep"),
                value=lambda free_running: False if free_running else None),
           Flag("--seed", "seed", dict(type=int)),
           Flag("--objects", "objects", dict(nargs="*", help="library objects of the starting scene")),
           Flag("--max-ticks", "max_ticks", dict(type=int, help="stop after this many control ticks")))),)
