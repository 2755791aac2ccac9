# Four-axle freight wagon, 22.5 t axle load, two Y25 bogies (1.8 m wheelbase, 9.0 m centres).
name: freight_wagon
description: 4-axle freight wagon, 22.5 t/axle, Y25 bogies
axle_offsets: [0.0, 1.8, 9.0, 10.8]      # m behind the leading axle
wheel_loads: [110362.5, 110362.5, 110362.5, 110362.5]   # N per wheel (22.5 t * 9.81 / 2)
speed: 27.7778                          # m/s (100 km/h), default; a scenario may override
