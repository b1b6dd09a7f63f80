"""The table-top segmenter (ch. 2.2.1, 3.3, 5.5.2): depth to points, the table by RANSAC, object clusters.

Pure modules: `cloud` (back-projection), `table` (the plane), `footprint` (hulls and rectangles in the table plane),
`segmentation` (the whole pipeline), `icp` (cluster identity across pushes), `cluster` (one segmented cluster as
arrays). `worker` is the bus adapter.
"""

from workers.worker_registry import WorkerEntry

WORKERS = (WorkerEntry(
    name="segmenter", command="segmenter", help="the table-top segmenter worker (table, clusters)",
    worker="workers.segmenter.worker:Segmenter", config="workers.segmenter.worker:SegmenterWorkerConfig",
    config_name="segmenter"),)
