# Passenger coach after the Manchester benchmark: body 32 t, bogies 2615 kg, wheelsets 1813 kg,
# wheelbase 2.56 m, bogie centres 19 m. Static axle load (32000 + 2*2615 + 4*1813)/4 kg.
name: passenger_coach
description: Manchester-benchmark passenger coach, 11.1 t/axle
axle_offsets: [0.0, 2.56, 19.0, 21.56]   # m behind the leading axle
wheel_loads: [54545.0, 54545.0, 54545.0, 54545.0]   # N per wheel
speed: 44.4444                           # m/s (160 km/h)
