# A redundant three-link arm (ArmParams.uno1989_with_hand): Uno, Kawato & Suzuki (1989)
# Table 1's upper arm and forearm and a light hand (not from the paper), SI units, one entry
# per link from the shoulder out (joints shoulder, elbow, wrist).
# The format of `mtc-plan --arm`, `mtc-request --arm` and `mtc-demo --arm`; the nodes take the
# same values as parameters from config/three_link.yaml.
mass: [0.9, 1.1, 0.4]          # kg, link masses M_i
length: [0.25, 0.35, 0.12]     # m, link lengths L_i
com: [0.11, 0.15, 0.06]        # m, joint to centre of mass S_i
inertia: [0.065, 0.1, 0.003]   # kg*m^2, link inertias I_i about the proximal joint
viscosity: [0.08, 0.08, 0.05]  # N*m*s/rad, joint viscosities b_i
