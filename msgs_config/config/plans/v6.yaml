# docs/model.md section 7, case V6: six substructures present from t = 0,
# a 0.5 N z step load at every tip frame from t = 0, open loop.
plan:
  name: v6
  description: Open-loop tip responses of a 6-substructure truss (paper Fig. 6a)
  sequence: v6              # assembly sequence in the substructure database
  t_end: 30.0               # s
  loads:
    - {target: every, frame: tip, force: 0.5, start: 0.0}    # N, from t = 0 on
  controller: {enabled: false}
