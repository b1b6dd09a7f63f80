"""Singulation (ch. 2): separating touching objects by pushing them apart.

Pure modules so far: `edges` (Scharr edges of the colour and depth images), `hypotheses` (each edge on a cluster
lifted to 3D, RANSAC lines, the vertical planes splitting the cluster into two hypothesised objects; boundary
orientation histograms), `push_vectors` (four pushes per boundary and the original's ranking), `outcome` (clusters
matched across a push, ICP's fit, split / merge / moved together, the push history, the singulated test). The
behaviour choice of ch. 2.2.4, the planner worker, its baselines and the experiment of ch. 2.3 are not built yet
(issue 16).
"""
