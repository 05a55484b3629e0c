# A solar power satellite segment, beyond the paper (docs/model.md section 8.5):
# a truss spine of two truss_bay13 and a wing of four panel_2x1 at its tip,
# the first panel's root edge attached to the spine's tip frame by the rigid
# fit (each root-edge node's w, theta_x, theta_y follow the frame's z
# translation and two small rotations). Assembled stage by stage, one
# substructure every 8 s; each new tip takes W = 2 N for 2 s (Eq. 25), the
# controllers are on.
plan:
  name: sps_segment
  description: Truss spine plus a four-panel wing, assembled stage by stage, controllers on
  sequence: sps_segment
  stage_interval: 8.0
  t_end: 60.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0, each_stage: true}
  controller: {enabled: true, law: pd_consensus}
