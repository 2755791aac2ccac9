# Stiff rail pad (typical EVA/HDPE-like). Per rail seat.
name: stiff_200
stiffness: 200.0e6          # N/m (200 kN/mm)
damping: 30.0e3             # N s/m
