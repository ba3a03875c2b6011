# Robot of JAERI-M 89-219 (Fig. 1) as this package assumes it: the paper gives no numbers,
# so m1 = m2 = 1 kg, d1 = a2 = 1 m and g = 9.80665 m/s^2 are an ASSUMPTION, not the paper's.
# link1_axial_inertia: 0 selects m1 d1^2 / 3, the value (2.39) uses for link 1's moment of
# inertia about the joint-1 axis. SI units throughout.
/**:
  ros__parameters:
    m1: 1.0                     # mass of link 1 [kg]
    m2: 1.0                     # mass of link 2 [kg]
    d1: 1.0                     # length of link 1 along the joint-1 axis [m]
    a2: 1.0                     # length of link 2 [m]
    g: 9.80665                  # gravitational acceleration along +z0 [m/s^2]
    link1_axial_inertia: 0.0    # [kg m^2]; 0 means m1 d1^2 / 3
    payload_mass: 0.0           # point mass at the tip of link 2 [kg] (none in the paper)
    payload_offset_x: 0.0       # its offset from the tip along x2 [m]
    payload_offset_y: 0.0       # its offset from the tip along y2 [m]
