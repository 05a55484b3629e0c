# On-orbit assembly from 1 to 10 truss_bay13 substructures with the
# controllers on. Each new substructure's tip takes the assembly impact
# W = 2 N for 2 s (Eq. 25); a stage ends when every |y_i| has stayed below
# 0.5 mm for 2 s (at least 5 s, at most 60 s), then the next one is appended.
plan:
  name: assembly10
  description: Grow the truss from 1 to 10 substructures, each stage ending when settled
  sequence: assembly10
  t_end: 600.0                  # s, upper bound; the run ends after the last stage
  stage_end: {rule: settled, threshold: 5.0e-4, hold: 2.0, min_duration: 5.0, max_duration: 60.0}
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0, each_stage: true}
  controller: {enabled: true, law: pd_consensus}
