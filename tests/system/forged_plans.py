"""The plans the forged-traffic tests and tests/system/flood_probe.py run (one text, so the probe measures
what the tests check)."""

#: A plan that grows one substructure every 0.5 s: every new stage is a new assembly state
#: (five stages of 0.5 s, 254 steps of 10 ms).
GROW5 = """
plan:
  name: grow5forged
  sequence: c5
  stage_end: {rule: duration, duration: 0.5}
  t_end: 4.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 0.2, each_stage: true}
  controller: {enabled: true, law: pd_consensus}
"""
