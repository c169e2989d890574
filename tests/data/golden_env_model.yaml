# A model file for tests/golden_env_settings.py: the identified C.1 rig's plant (rotors, friction on
# both joints with an elbow Stribeck hump, an actuation delay), numbers rounded.
format: pendubot_gym.model/1
name: golden_env_model
params: {m1: 0.5234602, m2: 0.6255677, l1: 0.2, lc1: 0.1474511, lc2: 0.2579393, I1: 0.0140227, I2: 0.0079228,
  g: 9.81, l2: 0.3, Ir1: 6.2872e-05, gr1: 6.0, Ir2: 0.00013191, gr2: 6.0}
friction:
  actuated: [0.0, 0.0, 0.0, 0.2560972, 37.152028, 0.00037047]
  unactuated: [0.2462376, 130.55345, 3.9166036, 0.1510447, 130.55345, 0.0059036]
actuation_delay: 0.0079888
