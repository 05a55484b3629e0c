# Seed of the substructure database (lss_core.database).
# `lss db init` creates the database from this file; `lss db import FILE`
# adds or replaces types and sequences from a file of the same format.
# Units are SI. Field reference: docs/formats.md and README.md, "Substructure
# database"; the validator is lss_core/lss_core/seed.py.
#
# substructure_types.NAME (NAME: letters, digits, _ . -):
#   kind: bay_truss | truss | plate   (plate: see the panel types below)
#   description: text                          (optional)
#   geometry:  bay_truss: {bays: int >= 1, bay_length: m, width: m}
#                         length = bays * bay_length
#              truss:     {nodes: [[x, y, z], ...] m, rods: [[a, b], ...]
#                          (0-based node indices), length: m (x offset to the
#                          next substructure)}
#   material:  {youngs_modulus: Pa > 0, density: kg/m^3 > 0,
#               poisson_ratio: -1 < nu < 0.5 (optional, default 0)}
#   section:   {area: m^2 > 0}
#   damping:   {stiffness_proportional: s >= 0}   C = beta K
#   frames:    root, tip, sensor, actuator (required) and any other names;
#              bay_truss: a frame index 0..bays (its 4 corner nodes);
#              truss: a list of node indices. root and tip have the same
#              node count and are joined node by node (tip of s to root of
#              s+1, placed `length` further along x).
#   A free substructure must have exactly 6 rigid-body modes (no mechanisms).
# kind: plate (a solar-array panel, docs/model.md section 8) instead has
#   geometry:  {size_x: m, size_y: m, thickness: m > 0, gap: m >= 0 (l_c of Eq. 1)}
#              length = size_x + gap
#   mesh:      {nx: int >= 1, ny: int >= 1}  ACM elements, aspect ratio <= 10
#   material:  {youngs_modulus: Pa > 0, density: kg/m^3 > 0, poisson_ratio: 0 < nu < 0.5}
#   damping:   {stiffness_proportional: s >= 0}
#   frames:    {x: m} the mesh nodes on the line x (root and tip must be such edges),
#              {x: m, y: m} one node (sensor, actuator), {y: m} a line along x.
#   No section. A panel may follow a panel (Eq. 1) or a truss (rigid fit to the
#   truss's tip frame); a truss may not follow a panel.
# assembly_sequences.NAME:
#   description: text (optional)
#   exactly one of these two keys, side by side with description:
#   types: [TYPE, ...]                          a list, or
#   repeat: {type: TYPE, count: int >= 1}       TYPE count times (not under types)
#   TYPE: defined in the same file or already in the database.
# Numbers are YAML 1.2 (7.0e10 is a float); unknown fields are errors.
schema_version: 1

substructure_types:
  truss_bay13:
    description: >-
      Square-section truss of 13 bays of 1.5 m (19.5 m), Table 1 of the
      MDMA paper and docs/model.md section 2.
    kind: bay_truss            # generated: longerons, battens, side-face and frame diagonals
    geometry:
      bays: 13                 # number of bays
      bay_length: 1.5          # m
      width: 1.5               # m, side of the square cross-section
    material:
      youngs_modulus: 7.0e10   # Pa
      density: 2700.0          # kg/m^3
      poisson_ratio: 0.27      # stored; rods do not use it
    section:
      area: 1.0e-4             # m^2, rod cross-section
    damping:
      stiffness_proportional: 0.002   # s, C = beta K
    frames:                    # frame index along x (0 .. bays)
      root: 0
      tip: 13
      sensor: 7
      actuator: 7

  panel_2x1:
    description: >-
      Solar-array panel 2 m x 1 m x 10 mm, 8 x 4 ACM plate elements (135 DOF,
      54 kg), docs/model.md section 8.
    kind: plate
    geometry:
      size_x: 2.0              # m, along x (the assembly direction)
      size_y: 1.0              # m
      thickness: 0.01          # m
      gap: 0.02                # m, l_c: rigid link to the next panel (Eq. 1)
    mesh: {nx: 8, ny: 4}       # elements along x and y
    material:
      youngs_modulus: 7.0e10   # Pa
      density: 2700.0          # kg/m^3
      poisson_ratio: 0.3
    damping:
      stiffness_proportional: 0.002   # s, C = beta K
    frames:
      root: {x: 0.0}           # the edge x = 0 (5 nodes)
      tip: {x: 2.0}            # the edge x = a
      sensor: {x: 1.0, y: 0.5} # the centre node
      actuator: {x: 1.0, y: 0.5}

  plate_leissa_1x1:
    description: >-
      Square plate 1 m x 1 m x 10 mm, 20 x 20 ACM elements, for the Leissa
      clamped-free-free-free check (plan leissa_cfff, docs/model.md section 8).
    kind: plate
    geometry: {size_x: 1.0, size_y: 1.0, thickness: 0.01, gap: 0.0}
    mesh: {nx: 20, ny: 20}
    material: {youngs_modulus: 7.0e10, density: 2700.0, poisson_ratio: 0.3}
    damping: {stiffness_proportional: 0.002}
    frames:
      root: {x: 0.0}
      tip: {x: 1.0}
      sensor: {x: 1.0, y: 1.0}     # a free corner
      actuator: {x: 1.0, y: 1.0}

assembly_sequences:
  v6:
    description: docs/model.md case V6, six truss_bay13 substructures (117 m)
    types: [truss_bay13, truss_bay13, truss_bay13, truss_bay13, truss_bay13, truss_bay13]
  c5:
    description: docs/model.md case C5, five substructures (97.5 m)
    types: [truss_bay13, truss_bay13, truss_bay13, truss_bay13, truss_bay13]
  c10:
    description: docs/model.md case C10, ten substructures (195 m)
    repeat: {type: truss_bay13, count: 10}
  v18:
    description: docs/model.md cases V18 and F18, eighteen substructures (351 m)
    repeat: {type: truss_bay13, count: 18}
  assembly10:
    description: On-orbit assembly from 1 to 10 substructures, controllers on
    repeat: {type: truss_bay13, count: 10}
  spine1000:
    description: A kilometre-class spine, 1000 truss_bay13 (19.5 km, 168,000 DOF, 12,000 multipliers)
    repeat: {type: truss_bay13, count: 1000}
  solar_wing6:
    description: docs/model.md case W6, a wing of six panel_2x1 (12.1 m), clamped at the root
    repeat: {type: panel_2x1, count: 6}
  leissa_cfff:
    description: One square plate clamped along x = 0 (Leissa's CFFF plate, docs/model.md section 8)
    types: [plate_leissa_1x1]
  sps_segment:
    description: A short truss spine (2 x truss_bay13) carrying a wing of four panel_2x1 at its tip
    types: [truss_bay13, truss_bay13, panel_2x1, panel_2x1, panel_2x1, panel_2x1]
