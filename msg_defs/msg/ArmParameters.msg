# Physical parameters of an n-link planar arm (Uno, Kawato & Suzuki 1989, eq. 3.1 and Table 1).
# Every array has one entry per link, from the shoulder outwards.
# Leave all arrays empty to use the receiving node's own arm (Table 1 unless configured otherwise).

float64[] mass        # link mass M_i, kg
float64[] length      # link length L_i, m
float64[] com         # distance S_i from the proximal joint to the link's centre of mass, m
float64[] inertia     # rotary inertia I_i of the link about its proximal joint, kg*m^2
float64[] viscosity   # joint viscosity b_i, N*m*s/rad (kg*m^2/s)
