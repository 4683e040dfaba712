# Spec 1.1 alternative: chain 1 - 2 - 3, only follower 1 hears the leader.
description: chain, 3 followers, follower 1 pinned
adjacency:
  - [0, 1, 0]
  - [1, 0, 1]
  - [0, 1, 0]
pinning: [1, 0, 0]
