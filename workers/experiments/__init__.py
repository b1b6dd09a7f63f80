"""The thesis's experiments, run in the simulator: `explore` (ch. 3.6, Tables 6 and 7, Figure 28) and
`compare_controllers` (ch. 5.2, Figure 42). `cell` is one robot stack with the experimenter's hands; `runner` runs
objects on several cells in parallel and keeps every finished attempt (resumable)."""
