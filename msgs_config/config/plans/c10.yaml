# docs/model.md section 7, case C10: ten substructures, W on the newest tip, controller on.
plan:
  name: c10
  description: Closed-loop vibration suppression of a 10-substructure truss (paper Fig. 11)
  sequence: c10
  t_end: 40.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
