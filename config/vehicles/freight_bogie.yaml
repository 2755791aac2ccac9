# One Y25 freight bogie of a 22.5 t-axle-load wagon (the paper's load case).
name: freight_bogie
description: Y25 bogie, 2 axles 1.8 m apart, 22.5 t/axle
axle_offsets: [0.0, 1.8]                 # m behind the leading axle
wheel_loads: [110362.5, 110362.5]        # N per wheel
speed: 27.7778                           # m/s (100 km/h)
