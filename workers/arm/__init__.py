"""The arm as behaviours see it, whoever drives it: the lockstep bus client of an arm (`driver`), what any arm port
promises (`motion`: its failure, its command fields) and the PR2 gripper's dimensions (`gripper`). Imports no
simulator, so a behaviour executor runs beside a real robot's driver as beside `pushlab sim`."""
