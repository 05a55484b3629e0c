# docs/model.md section 7, case C5: five substructures, the assembly impact
# W = 2 N (Eq. 25) on the newest tip for t <= 2 s, consensus PD on.
plan:
  name: c5
  description: Closed-loop vibration suppression of a 5-substructure truss (paper Fig. 10)
  sequence: c5
  t_end: 30.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
