# Gains and settings of the reference policy (agents/reference.py): the robust energy swing-up
# (18a)-(18b), the switching supervisor of section V-B, LQR (36)-(39) and the observer-based law (40).
# The seed's Table I (its gains) is missing from the extracted text; every value below was tuned
# here on seeds 100-131 of PendubotSwingUpRandomized-v0 and evaluated on seeds 0-99
# (scripts/reproduce_paper.py). Units: SI; torques in N m.
#
# Two designs share the structure and differ in how they treat the control period:
#   continuous  the paper's design for its 1 ms loop: control.lqr on (35), explicit-Euler observer.
#   discrete    control.dlqr on the exact zero-order-hold discretisation of (35) at the env's
#               control period; works from 1 ms to the env's default 10 ms (the stretch goal).
# ReferencePolicy.from_env(env) uses `default_design`; pass design="continuous" for the paper's.
default_design: discrete

designs:
  continuous:
    swing_up:
      # (18a) tau = (-KD Fa - KP qt - dqa - Dhat sat(dqa/dw)) / (KE Et + KD Ga).
      # KD/KE = 0.0909 > 2 th1 (th4 + th5) = 0.0844 (eom2015): the denominator stays > 0.
      # KD/KE close to the bound lets the law act hard while the energy is low, which is what
      # gets the arm into the switching region on its first approach (about 1.6 s). Success is a
      # plateau for KP/KE in [0.7, 1.15] and KD/KE in [0.088, 0.09] at KE = 3.3 (1 and 2 ms);
      # it collapses for KE <= 2.9 or KD/KE >= 0.1 (the law then converges to the homoclinic
      # orbit too slowly to switch within 10 s).
      KE: 3.3
      KD: 0.3
      KP: 3.3
      # (18b): Dhat' = delta |dqa| outside the dead zone |dqa| <= dw. delta matters a lot:
      # 32 tuning seeds at 1 ms gave 28 % success for delta = 0 (the plain law with observer
      # compensation), 97 % for 0.02, 100 % for 0.05, 91 % for 0.1. dw hardly matters.
      dw: 0.1
      delta: 0.05
      Dhat0: 0.0
      Dhat_max: 10.0
    # Evaluate (18a) at the state predicted this fraction of the period ahead (0.5: the midpoint
    # of the torque hold, removing the hold's average delay). With KE = KP = 2.86, KD = 0.257 the
    # 1 ms hold makes V rise in the final approach (0.017 -> 0.04 in 4 s, frictionless) and 0.5
    # restores the decrease (-> 1e-4). With the gains above the hold matters little (V -> 5e-4 at
    # 1 ms, -> 0 at 0.2 ms) while the prediction changes the first approach; kept off.
    swing_up_lead: 0.0
    balance:
      # Q on (qa - pi/2, qu, dqa, dqu), R on tau. K = (-37.5, -34.1, -5.80, -3.16). Softer or
      # harder Q/R did not enlarge the region it catches under the 5 N m limit (same 16 of the
      # 24 corners and face centres of the switching box; 99 % of random starts in the box).
      Q: [10.0, 10.0, 1.0, 1.0]
      R: 1.0
      discrete: false
    observer:
      # L = 100 1/s: estimate lag 10 ms; Euler needs L dt < 2.
      L: 100.0
      discretization: euler
      # Also cancel the estimated friction, -Omega_a_hat / Ga, during the swing-up. The seed says
      # the friction of both links is "completely compensated ... during the swing-up motion"
      # (Fig. 4a-b); without it the actuated friction holds link 1 still near the top and the
      # energy stops 0.05-0.2 J short of E_top (82 % success instead of 100 %).
      compensate_swing_up: true

  discrete:
    swing_up: {KE: 3.3, KD: 0.3, KP: 3.3, dw: 0.1, delta: 0.07, Dhat0: 0.0, Dhat_max: 10.0}
    swing_up_lead: 0.0
    # Same weights; dlqr(Ad, Bd, Q dt, R dt). At 10 ms K = (-9.5, -9.6, -1.44, -0.82); the
    # continuous K would put a closed-loop pole at |z| = 2.95 (unstable) at 10 ms.
    balance: {Q: [10.0, 10.0, 1.0, 1.0], R: 1.0, discrete: true}
    # beta = L dt per step: 0.1 at 1 ms, 1.0 (the dead-beat estimate) at 10 ms. The exact
    # discretisation (beta = 1 - exp(-L dt) = 0.63 at 10 ms) lags and loses the swing-up.
    observer: {L: 100.0, discretization: euler, compensate_swing_up: true}

supervisor:
  # Section V-B: |qa - pi/2| <= 0.35, |qu| <= 0.4, |dqa| <= 0.3, |dqu| <= 0.3.
  region: [0.35, 0.4, 0.3, 0.3]
  # And e^T P e <= level (P: the LQR's Riccati solution): the corners of the box where qa - pi/2
  # and qu have the same sign (link 2 far from vertical) are outside what the saturated LQR
  # catches. 300 random starts in the box: every one with e^T P e <= 36 was caught. null: off.
  lyapunov_level: 20.0
  # Back to swing-up when balancing loses the arm: |qa - pi/2| > 1.0 or |qu| > 1.0 rad. null: off.
  fallback: [1.0, 1.0]

# The derivative filter (50) for measured_angles=True (the paper's rig: wc = 10 rad/s, zeta = 0.7).
velocity_filter: {wc: 10.0, zeta: 0.7}
