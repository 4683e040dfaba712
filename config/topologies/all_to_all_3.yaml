# Spec 1.1 default: undirected all-to-all follower graph, every follower pinned (the leader broadcasts).
description: all-to-all, 3 followers, all pinned
adjacency:
  - [0, 1, 1]
  - [1, 0, 1]
  - [1, 1, 0]
pinning: [1, 1, 1]
