# Soft ballast bed (poor subgrade).
name: soft
bed_modulus: 0.05e9         # N/m^3
damping_per_area: 1.0e5     # N s/m^3
