"""The object tracker (ch. 3.3): single-object tracking over the segmenter's clusters, seen through a perceptual
proxy (`proxies`, a registry of plug-ins). `tracker` is pure; `worker` is the bus adapter; `evaluation` measures
every proxy against the simulator's ground truth (`pushlab eval perception`)."""
