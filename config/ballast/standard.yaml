# Ballast bed on a good subgrade.
name: standard
bed_modulus: 0.1e9          # N/m^3 (0.1 N/mm^3), Winkler bed under the sleeper
damping_per_area: 1.6e5     # N s/m^3 (about 60 kN s/m per half B70 sleeper)
