# The kilometre graph (issue 23): 1000 truss_bay13 (19.5 km, 168,000 DOF) all attached at t = 0,
# W of Eq. 25 (2 N for 2 s) on the newest (1000th) tip, a consensus PD controller on every substructure,
# 1 s simulated (100 steps). What `lss bench --distributed-only --km` runs at N = 1000.
plan:
  name: km1000
  description: Closed loop of 1000 truss_bay13 attached at t = 0, W on the newest tip, 1 s (the kilometre graph)
  sequence: spine1000
  t_end: 1.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
