"""The table-top segmenter (ch. 2.2.1, 3.3, 5.5.2): depth to points, the table by RANSAC, object clusters.

Pure modules: `cloud` (back-projection), `table` (the plane), `footprint` (hulls and rectangles in the table plane),
`segmentation` (the whole pipeline), `icp` (cluster identity across pushes). `worker` is the bus adapter.
"""
