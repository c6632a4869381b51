"""MuJoCo simulation layer: WAM + BarrettHand model assembly, kinematics, touch execution."""
