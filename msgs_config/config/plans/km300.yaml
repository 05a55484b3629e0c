# The kilometre graph at N = 300 (issue 23): 300 truss_bay13 (5.85 km, 50,400 DOF) all attached at t = 0,
# W of Eq. 25 (2 N for 2 s) on the newest (300th) tip, a consensus PD controller on every substructure,
# 1 s simulated (100 steps). What `lss bench --distributed-only --km` runs at N = 300. The stages are
# written out (the substructure database has no sequence of 300): 50 lines of 6, every one at t = 0.
plan:
  name: km300
  description: Closed loop of 300 truss_bay13 attached at t = 0, W on the newest tip, 1 s (the kilometre graph)
  t_end: 1.0
  stages: [
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13},
    {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}
  ]
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
