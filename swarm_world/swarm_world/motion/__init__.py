"""How robots move: r-one kinematics and contact physics."""
