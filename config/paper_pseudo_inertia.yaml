# Pseudo-inertia matrices J = integral of r r^T dm of JAERI-M 89-219, exactly as printed in
# (2.28) and (2.29), evaluated for m1 = m2 = 1 kg and d1 = a2 = 1 m (the entries scale with
# m for the last row/column and m * length^2 for the upper 3x3 block, so the verdict holds
# for every positive m and length). Audit with:
#   python -m twolink_dynamics.tools.check_model --pseudo-inertia config/paper_pseudo_inertia.yaml
# Row/column order: x, y, z, 1 of the link's own frame (frame 1 for link 1, frame 2 for link 2).
links:
  J1 (2.28) as printed:
    description: >-
      link 1: J1[2][2] = m1 d1^2/3, J1[1][3] = J1[3][1] = m1 d1/2, J1[3][3] = m1.
      The second moment sits on z1 while the centre of mass (0, d1/2, 0) is on y1.
    matrix:
      - [0.0, 0.0, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 0.5]
      - [0.0, 0.0, 0.3333333333333333, 0.0]
      - [0.0, 0.5, 0.0, 1.0]
  J2 (2.29) as printed:
    description: >-
      link 2, a uniform thin rod along x2: J2[0][0] = m2 a2^2/3, J2[0][3] = J2[3][0] = -m2 a2/2,
      J2[3][3] = m2.
    matrix:
      - [0.3333333333333333, 0.0, 0.0, -0.5]
      - [0.0, 0.0, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 0.0]
      - [-0.5, 0.0, 0.0, 1.0]
