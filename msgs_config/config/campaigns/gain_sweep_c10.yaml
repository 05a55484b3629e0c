# Which gains of the last substructure damp the c10 truss fastest? A 5 x 5 grid of
# its Eq. 23 kp and kd (the other gains keep the law's defaults), 25 cases and the
# base plan (kp = 100 N/m, kd = 50 N s/m). Format: docs/campaigns.md.
campaign:
  name: gain_sweep_c10
  description: 5 x 5 grid of the last substructure's kp and kd on c10
  plan: c10
  variations:
    - path: controller.gains.last.kp
      grid: {start: 25.0, stop: 400.0, num: 5, spacing: log}     # N/m
    - path: controller.gains.last.kd
      grid: {start: 12.5, stop: 200.0, num: 5, spacing: log}     # N s/m
