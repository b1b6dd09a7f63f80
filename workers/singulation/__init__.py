"""Singulation (ch. 2): separating touching objects by pushing them apart.

Pure modules: `edges` (Scharr edges of the colour and depth images), `hypotheses` (each edge on a cluster lifted to
3D, RANSAC lines, the vertical planes splitting the cluster into two hypothesised objects; boundary orientation
histograms), `push_vectors` (four pushes per boundary and the original's ranking; pushes through a centroid for the
baselines), `outcome` (clusters matched across a push, ICP's fit, split / merge / moved together, the push history,
the singulated test), `methods` (the registered push choices: ``guided``, ``rand_icp``, ``fixed``), `behaviours`
(the push behaviour and arm of ch. 2.2.4), `planner` (the loop without a bus), `markers` (its state for Foxglove).
`worker` is the bus adapter (``planning/singulate``); the executor carries out its pushes
(`workers.executor.push_vector`). Scenes and the experiment of ch. 2.3 are system-level:
`workers.experiments.singulation` (``pushlab run singulate``, ``pushlab singulate --scene``), and its benchmark
`workers.experiments.singulation_bench` (``pushlab bench singulation``).
"""

from workers.worker_registry import WorkerEntry

WORKERS = (WorkerEntry(
    name="singulation", command="singulation", help="the singulation planner worker (planning/singulate, ch. 2)",
    worker="workers.singulation.worker:SingulationPlannerWorker", config="workers.singulation.worker:SingulationConfig",
    config_name="singulation"),)
