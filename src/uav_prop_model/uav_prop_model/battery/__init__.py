"""The battery: equivalent circuit (eqs. 2-5) and the pack from its nameplate, the filters that
estimate its state (fixed-parameter and adaptive EKF), and endurance from that state."""
