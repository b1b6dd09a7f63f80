"""Affordance-based behaviours (ch. 3): perceptual proxy x control law x behaviour primitive.

Pure modules: `behaviour` (one behaviour over an arm port and a perception port), `controllers` (the registered
control laws, one file each), `primitives` (the registered primitives, one file each, each owning its placement),
`dynamics` (the models MPC plans with), `mpc` (the OSQP model-predictive controller and the plan-once baseline),
`monitoring` (the abort and success rules of ch. 3.2.4). `worker` is the bus adapter; `episode` is the main job's
client; `bench` is ``pushlab bench mpc``.
"""

from workers.worker_registry import WorkerEntry

WORKERS = (
    WorkerEntry(name="executor", command="executor", help="the behaviour executor worker (control/behaviour)",
                worker="workers.executor.worker:Executor", config="workers.executor.worker:ExecutorConfig",
                config_name="executor"),
    WorkerEntry(name="episode", command="episode",
                help="one push-to-goal episode against running workers (the main job's client)",
                worker="workers.executor.episode:Episode", config="workers.executor.episode:EpisodeConfig",
                config_name="episode"),
)
