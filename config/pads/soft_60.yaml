# Soft high-speed rail pad. Per rail seat.
name: soft_60
stiffness: 60.0e6           # N/m (60 kN/mm)
damping: 45.0e3             # N s/m
