# RealAIGym's real pendubot design C.1 as DFKI identified it (model 1.0), in this package's terms:
# their inertias about the joints converted to the centres of mass (the preset dfki_c1_hw), one motor
# type at both joints (Ir, gear ratio 6), and their friction b v + cf atan(100 v) exactly: the atan
# Coulomb form with the coefficients (0, 0, 0, cf, 100, b) (pendubot_gym.dynamics.friction.atan_law).
# Source: DFKI RIC Underactuated Lab, double_pendulum, BSD-3-Clause.
# Load: gym.make(env_id, model='dfki_c1_model_1.0')
format: pendubot_gym.model/1
name: dfki_c1_model_1.0
params: {m1: 0.5234602302310271, m2: 0.6255677234174437, l1: 0.2, lc1: 0.2, lc2: 0.25569305436052964, I1: 0.010948790382272026,
  I2: 0.009970894693799519, g: 9.81, l2: 0.3, Ir1: 6.287203962819607e-05, gr1: 6.0, Ir2: 6.287203962819607e-05,
  gr2: 6.0}
friction:
  actuated: [0.0, 0.0, 0.0, 0.16, 100.0, 0.001]
  unactuated: [0.0, 0.0, 0.0, 0.12, 100.0, 0.001]
coulomb: atan
actuation_delay: 0.0
identification:
  source: 'DFKI RIC Underactuated Lab, double_pendulum (BSD-3-Clause): data/system_identification/identified_parameters/design_C.1/model_1.0/model_parameters.yml'
  friction_law: b v + cf atan(100 v), exact (Coulomb form atan)
  b: [0.001, 0.001]
  cf: [0.16, 0.12]
  friction_map_worst_error_Nm: [0.0, 0.0]
  friction_map_v_max: 20.0
