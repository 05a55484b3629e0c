# docs/model.md section 8, the analytic check: one square plate, a = b = 1 m,
# h = 0.01 m, E = 70 GPa, nu = 0.3, rho = 2700 kg/m^3, a 20 x 20 ACM mesh,
# the edge x = 0 clamped (Eq. 4), the other three free. Its first three
# frequency parameters omega a^2 sqrt(rho h / D) are Leissa's 3.492, 8.525,
# 21.43 to within 1 %: `lss modes --plan leissa_cfff --count 3 --json`.
# Run with `lss simulate`: a 1 N step on the free corner (frame tip: the
# edge x = a, split over its 21 nodes), open loop.
plan:
  name: leissa_cfff
  description: Clamped-free-free-free square plate (Leissa's check), a tip-edge step load
  sequence: leissa_cfff
  t_end: 2.0
  loads:
    - {target: every, frame: tip, force: 1.0, start: 0.0}
  controller: {enabled: false}
