# docs/model.md section 8, case W6: six panel_2x1 present from t = 0 (a 12.1 m
# wing, clamped at the root, panels joined by Eq. 1), the assembly impact
# W = 2 N (Eq. 25) on the newest (6th) panel's tip edge for t <= 2 s, split
# over its 5 nodes, one consensus-PD controller per panel (Eq. 23-24, sensor
# and actuator at each panel's centre node). `lss modes --plan solar_wing6`:
# stages 1 ... 6 panels.
plan:
  name: solar_wing6
  description: A six-panel solar wing, assembly impact at the tip, controllers on (case W6)
  sequence: solar_wing6
  t_end: 30.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
