"""Singulation (ch. 2): separating touching objects by pushing them apart.

Pure modules so far: `edges` (Scharr edges of the colour and depth images), `hypotheses` (each edge on a cluster
lifted to 3D, a RANSAC line, the vertical plane splitting the cluster into two hypothesised objects; boundary
orientation histograms). The push-vector ranking, the ICP outcome explanation, the planner worker and the
experiment of ch. 2.3 are not built yet (issue 16).
"""
