# A kilometre-class spine: 1000 truss_bay13 (19.5 km, 168,000 DOF, 12,000 multipliers)
# appended one by one, a stage every 0.1 s of simulated time (the last at 99.9 s), then
# 10 s of free response; the tip load of V18 (0.05 N on every present tip frame) throughout.
plan:
  name: spine1000
  description: Growth from 1 to 1000 substructures, one every 0.1 s, then 10 s of response (open loop)
  sequence: spine1000
  stage_interval: 0.1
  t_end: 109.9
  loads:
    - {target: every, frame: tip, force: 0.05, start: 0.0}
  controller: {enabled: false}
