# docs/model.md section 7, case V18: eighteen substructures, 0.05 N at every tip frame.
plan:
  name: v18
  description: Open-loop tip responses of an 18-substructure truss (paper Fig. 6b)
  sequence: v18
  t_end: 30.0
  loads:
    - {target: every, frame: tip, force: 0.05, start: 0.0}
  controller: {enabled: false}
