# How robust is the assembly of ten substructures to material and timing dispersions?
# Each instance's Young's modulus and density are drawn independently, normal with a
# 5 % standard deviation about the type's values (each dispersed instance becomes a
# derived type of its own), and the shortest stage length is dispersed about its 5 s.
# 64 samples, seed fixed. Format: docs/campaigns.md.
campaign:
  name: dispersion_assembly10
  description: E and density 5 % normal per instance, and the stage timing, on assembly10
  plan: assembly10
  samples: 64
  seed: 20240611
  variations:
    - path: stages[*].material.youngs_modulus
      relative: true
      distribution: {kind: normal, mean: 1.0, std: 0.05}
    - path: stages[*].material.density
      relative: true
      distribution: {kind: normal, mean: 1.0, std: 0.05}
    - path: stage_end.min_duration
      distribution: {kind: truncnormal, mean: 5.0, std: 1.0, low: 3.0, high: 7.0}   # s
