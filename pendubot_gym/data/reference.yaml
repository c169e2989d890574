# Gains and settings of the reference policy (agents/reference.py): the robust energy swing-up
# (18a)-(18b), the switching supervisor of section V-B, LQR (36)-(39) and the observer-based law (40).
# The paper's Table I (its gains) is missing from the text followed here; every value below was tuned
# here on seeds 100-131 of PendubotSwingUpRandomized-v0 and evaluated on seeds 0-99
# (scripts/reproduce_paper.py). Units: SI; torques in N m.
#
# Two designs share the structure and differ in how they treat the control period:
#   continuous  the paper's design for its 1 ms loop: control.lqr on (35), explicit-Euler observer.
#   discrete    control.dlqr on the exact zero-order-hold discretisation of (35) at the env's
#               control period; works from 1 ms to the env's default 10 ms (97 % at 10 ms).
# ReferencePolicy.from_env(env) uses `default_design`; pass design="continuous" for the paper's.
# dfki_c1 (RealAIGym's pendubot preset, 6 N m, 2 ms) is a separate design, chosen explicitly.
# A design block's keys (e.g. its own `supervisor`) take precedence over the top-level ones.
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
      # Also cancel the estimated friction, -Omega_a_hat / Ga, during the swing-up. The paper says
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

  # RealAIGym's pendubot C.1 (params="dfki_c1": m = (0.523, 0.626) kg, l1 = 0.2 m) at their
  # leaderboard settings: 6 N m, 2 ms, frictionless (pendubot_gym.benchmarks.comparison passes
  # design="dfki_c1" for that plant; from_env never picks it by itself). Tuned on seeds 100-131 of
  # PendubotSwingUp-v0 with params="dfki_c1", torque_limit=6, control_dt=0.002, friction="none".
  dfki_c1:
    # KD / KE = 0.567 > 2 th1 (th4 + th5) = 0.436 on this plant (eom2015's 0.0909 breaks it).
    # A narrow plateau again: on 32 tuning seeds 100 % at (KE, KD, KP) = (0.6, 0.34, 2.6) and its
    # neighbours KE 0.55-0.65, KD 0.33-0.34, KP 2.2-3.0 (97-100 %); it drops to 10-80 % for
    # KD >= 0.36 or KE >= 0.75. With KE = 1, KD = 0.5, KP = 1-2 the first pump overshoots E_top by 0.1-0.9 J and link 2 circles for the rest of the episode (the
    # energy only bleeds off through link 1's motion, which KP holds still).
    swing_up: {KE: 0.6, KD: 0.34, KP: 2.6, dw: 0.1, delta: 0.07, Dhat0: 0.0, Dhat_max: 10.0}
    # Here the 2 ms hold matters: without the midpoint prediction these gains score 97 % (final
    # state) / 88 % (last 2 s upright) on the 32 tuning seeds, against 100 % / 100 % with it.
    swing_up_lead: 0.5
    # eom2015's weights on the heavier arm, dlqr at 2 ms: K = (-53.7, -51.3, -12.5, -9.09).
    balance: {Q: [10.0, 10.0, 1.0, 1.0], R: 1.0, discrete: true}
    # beta = L dt = 0.2 at 2 ms. Frictionless plant: the estimate only absorbs the sampling error.
    observer: {L: 100.0, discretization: euler, compensate_swing_up: true}
    # Overrides the top-level supervisor for this design. The swing-up brings link 2 up fast
    # (|dqu| 2-4 rad/s as qu crosses 0.4 rad), so the box's speed bounds are widened to (1, 3) rad/s
    # and the Lyapunov level (this plant's P) tightened to 8: of 200 random starts in
    # (0.5, 0.5, 3, 3) around upright, every one with e^T P e < 8.2 was caught by the 6 N m LQR.
    # With the top-level supervisor these gains score 81 % on the tuning seeds.
    supervisor:
      region: [0.35, 0.4, 1.0, 3.0]
      lyapunov_level: 8.0
      fallback: [1.0, 1.0]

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

# The extended reference (agents/extended.py): beyond the paper, for friction on the
# passive joint. It builds on a paper design above (`base_design`: its (18a) gains and hold
# prediction, its LQR and its switching region) and adds the elbow's row to the observer, an
# online estimate of the elbow's Coulomb level, a rigid swing-up and a stuck-elbow balance
# (agents/stuck_elbow.py) and the disturbance-shifted LQR (agents/shifted_balance.py). Tuned on
# seeds 0-49 of the C.1 friction scenario (dfki_c1, 6 N m, 2 ms, DFKI's friction law on both joints,
# every coefficient x log-U[0.5, 2]) and on the elbow sweep's seeds 0-19; scripts/elbow_friction.py
# evaluates seeds 0-99 and, held out, 1000-1099 (100 % on both).
extended:
  default_design: dfki_c1
  designs:
    dfki_c1:
      base_design: dfki_c1
      # Both rows with the paper's gain: L = 100 1/s, beta = L dt = 0.2 at 2 ms.
      observer: {L: 100.0, discretization: euler}
      # -d_u = c sign(dqu) + b dqu fitted on samples with |dqu| > 0.1 rad/s; 50 of them (0.1 s of
      # sliding) before the estimate counts. On the scenario's seeds it comes out 1-26 % (median 9 %)
      # under the elbow's level at speed (the observer's lag), a safe side for c_hold below.
      estimator: {v_min: 0.1, n_min: 50}
      energy:
        # (18a) aims at E_top + loss_gain pi c_hat: the elbow's Coulomb loss over two half turns of
        # link 2 relative to link 1. Without it the law stalls 0.5-2 J short for c >= 0.07 N m.
        loss_gain: 2.0
        # Hand over to the rigid swing-up once E > E_top - pumped_margin (J), for good. 0.2 J is
        # reached too late on the weakest elbows (c < 0.08 N m); 0.5-2 J all score 100 %.
        pumped_margin: 1.0
      rigid:
        # The rigid swing-up and stuck balance need the elbow to transmit torque: only when
        # c_hat >= c_min (N m). Below, (18a) and the shifted LQR (the paper's path).
        c_min: 0.05
        U: 20.0
        ke: 1.0
        # Relative-angle loop: |qu| stays under 0.16 rad while pumping (qu_ss = m12 U / (th2 kq)).
        kq: 200.0
        kdq: 28.0
      stuck:
        # The stuck balance holds at most hold_fraction c_hat across the elbow (c_hat is low
        # already, so the elbow never slipped on the tuning seeds).
        hold_fraction: 0.8
        # PD within the stick interval near the top. (100, 20) chatters against the interval's
        # edges on the weakest elbows (86 % at c < 0.08 N m); (40, 12) scores 100 %.
        kp: 40.0
        kd: 12.0
        ke: 20.0
        near: 0.2
        margin: 0.6
        # Hand over when the elbow is at rest relative to link 1 (|dqu| < v_stick rad/s) with
        # |qu| < qu_max rad and the top reachable; back to swing-up when it slips (|dqu| > v_slip).
        v_stick: 0.03
        v_slip: 0.15
        qu_max: 0.3
        # Both tests may see dqu through a first-order low-pass of this time constant (s; 0: off).
        # With 0.05 rad/s of velocity noise 0.02 s lifts the scenario from 25 % to 75 % (20 episodes),
        # but without noise it delays the hand-over (median time to balance 2.64 -> 2.77 s, slips in
        # 8 of 100 episodes, 95 % at 0.075 N m): off by default.
        v_filter: 0.0
      # Set-point shift of the free balance: |d_u| / th5 capped at 0.5.
      shifted: {max_ratio: 0.5}
