# Link-fault sweep: S0 on a chain 1 - 2 - 3 (only follower 1 hears the leader), every neighbour
# link losing 0, 10, 20 and 30 % of its messages (drawn per link and step from the seed; a
# follower keeps the newest state that arrived). Scored on follower 3, the end of the chain, which
# knows the leader only through its neighbours. The consensus laws run here (FTSMC and the nominal
# consensus law); the baselines track the leader directly and need every follower pinned.
#
#   hydrosync compare config/link_drop_sweep.yaml --out runs/link_drop_sweep
#
# writes the table to runs/link_drop_sweep/results.md (one section per drop rate).
comparison:
  name: link drop sweep
  description: S0 on a chain with message drops on every neighbour link, scored on follower 3
  controllers: [ftsmc, nominal]
  scenarios:
    - file: scenarios/s0_step_disturbances.yaml
      name: S0-chain-drop0
      description: S0 on a chain, 0 % of the messages on every link dropped
      override:
        topology: {adjacency: [[0, 1, 0], [1, 0, 1], [0, 1, 0]], pinning: [1, 0, 0]}
        metrics: {follower: 3}
        links: [{edges: all, drop: 0.0}]
    - file: scenarios/s0_step_disturbances.yaml
      name: S0-chain-drop10
      description: S0 on a chain, 10 % of the messages on every link dropped
      override:
        topology: {adjacency: [[0, 1, 0], [1, 0, 1], [0, 1, 0]], pinning: [1, 0, 0]}
        metrics: {follower: 3}
        links: [{edges: all, drop: 0.1}]
    - file: scenarios/s0_step_disturbances.yaml
      name: S0-chain-drop20
      description: S0 on a chain, 20 % of the messages on every link dropped
      override:
        topology: {adjacency: [[0, 1, 0], [1, 0, 1], [0, 1, 0]], pinning: [1, 0, 0]}
        metrics: {follower: 3}
        links: [{edges: all, drop: 0.2}]
    - file: scenarios/s0_step_disturbances.yaml
      name: S0-chain-drop30
      description: S0 on a chain, 30 % of the messages on every link dropped
      override:
        topology: {adjacency: [[0, 1, 0], [1, 0, 1], [0, 1, 0]], pinning: [1, 0, 0]}
        metrics: {follower: 3}
        links: [{edges: all, drop: 0.3}]
