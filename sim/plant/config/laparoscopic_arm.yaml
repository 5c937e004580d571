# The default simulated laparoscopic arm of trocar (trocar::plant).
#
# Structure: Table 1 of the paper (Khalil–Dombre modified DH, 11 joints + end frame, joint 1
# prismatic, η_j active/passive kept). The structure is fixed by the paper; this file gives what
# the paper leaves open. Identical to trocar::plant::laparoscopic_arm_defaults() (a test checks).
#
# Units: SI (m, kg, kg·m², rad, s, N, N·m). Every body is given in its own DH frame j, inertia
# about its centre of mass as [ixx, iyy, izz, ixy, ixz, iyz]. Motor quantities are reflected to
# the joint side (rotor inertia × N², gearbox friction at the output). All joints j1..j11 must
# be present; unknown keys are refused.
#
# Picture: a cart-mounted arm above the patient. Joint 1 lifts a column (ball screw), joints 2–3
# are a horizontal SCARA (A1, A2), joints 4–6 a passive, braked set-up wrist, B2 the drop to the
# pivot just above the incision, joints 7–9 an active orienting wrist, joints 10–11 the
# end-effector: 10 pivots the instrument about the incision point (joint axis near horizontal),
# 11 rolls it about its own axis (z11 is the instrument axis; the end frame sits B3 along it).

lengths:
  A1: 0.35   # shoulder link: reach of a bedside SCARA arm
  A2: 0.30   # elbow link
  B1: 0.30   # nominal column height (joint 1 moves about it) and the wrist offset r5 (Table 1)
  B2: 0.40   # drop from the set-up wrist to the pivot above the incision
  B3: 0.27   # instrument inside the abdomen: section 4 asks for 0.24–0.30 m from the incision

joints:
  # Column carriage: aluminium block 0.12 × 0.12 × 0.20 m, 4 kg.
  j1:
    body: {mass: 4.0, com: [0.0, 0.0, -0.05], inertia: [0.01813, 0.01813, 0.0096, 0, 0, 0]}
    friction: {viscous: 50.0, coulomb: 5.0, coulomb_velocity: 0.002}  # linear guides [N·s/m, N]
    motor:  # ball screw, 5 mm lead: reflected rotor + screw mass 5 kg, 600 N peak
      inertia: 5.0
      friction: {viscous: 200.0, coulomb: 20.0, coulomb_velocity: 0.002}
      torque_limit: 600.0
      gear_ratio: 1.0
      counts_per_rev: 4096
      screw_lead: 0.005
    hold: {position: 0.0, kp: 2.0e5, kd: 4.0e3}
  # Shoulder link: 0.35 m aluminium tube (r 40 mm) with its drive, 3 kg; slender-rod inertia.
  j2:
    body: {mass: 3.0, com: [0.175, 0.0, 0.0], inertia: [0.0024, 0.031825, 0.031825, 0, 0, 0]}
    friction: {viscous: 0.5, coulomb: 0.5, coulomb_velocity: 0.01}
    motor:  # 100:1 harmonic drive, rotor 5e-5 kg·m² → 0.5 kg·m², 60 N·m peak
      inertia: 0.5
      friction: {viscous: 1.0, coulomb: 1.0, coulomb_velocity: 0.01}
      torque_limit: 60.0
      gear_ratio: 100.0
      counts_per_rev: 4096
    hold: {position: 0.5, kp: 3000.0, kd: 80.0}
  # Elbow link: 0.30 m tube (r 35 mm), 2.2 kg.
  j3:
    body: {mass: 2.2, com: [0.15, 0.0, 0.0], inertia: [0.0013475, 0.017174, 0.017174, 0, 0, 0]}
    friction: {viscous: 0.5, coulomb: 0.5, coulomb_velocity: 0.01}
    motor:
      inertia: 0.5
      friction: {viscous: 1.0, coulomb: 1.0, coulomb_velocity: 0.01}
      torque_limit: 60.0
      gear_ratio: 100.0
      counts_per_rev: 4096
    hold: {position: -1.2, kp: 3000.0, kd: 80.0}
  # Passive set-up wrist (η = 0): braked. scenario.passive: locked folds it rigidly into the chain
  # at its hold position; braked makes each a free body on its brake's torsional compliance
  # (2e4 N·m/rad: a spring-applied brake through its shaft, the class of a size-25 harmonic
  # drive's stiffness; damping 20 N·m·s/rad), read by a 20-bit joint-side encoder. Joint 5 turns
  # only 0.027 kg·m² at the hold pose: its brake's mode must stay within the RK4 step's reach
  # (ω·h ≤ 0.03, see integration), so it is the smaller 2.5e3 N·m/rad brake (305 rad/s, ζ 0.15).
  j4:  # 0.30 m (B1) arm along −y4, 1.5 kg
    body: {mass: 1.5, com: [0.0, -0.15, 0.0], inertia: [0.0115875, 0.000675, 0.0115875, 0, 0, 0]}
    hold: {position: 0.3}
    brake: {stiffness: 2.0e4, damping: 20.0}
  j5:  # knuckle, 0.8 kg sphere of radius 40 mm
    body: {mass: 0.8, com: [0.0, 0.0, 0.02], inertia: [0.000512, 0.000512, 0.000512, 0, 0, 0]}
    hold: {position: 0.4}
    brake: {stiffness: 2.5e3, damping: 2.5}
  j6:  # 0.40 m (B2) drop along −y6, carbon tube, 1.2 kg
    body: {mass: 1.2, com: [0.0, -0.2, 0.0], inertia: [0.0161875, 0.000375, 0.0161875, 0, 0, 0]}
    hold: {position: -0.3}
    brake: {stiffness: 2.0e4, damping: 20.0}
  # Active orienting wrist at the pivot: three stacked knuckles (spheres r 35, 30, 25 mm).
  j7:
    body: {mass: 0.6, com: [0.0, 0.0, 0.0], inertia: [0.000294, 0.000294, 0.000294, 0, 0, 0]}
    friction: {viscous: 0.02, coulomb: 0.02, coulomb_velocity: 0.01}
    motor: &wrist_motor  # 100:1 gearhead, rotor 5e-6 kg·m² → 0.05 kg·m², 10 N·m
      inertia: 0.05
      friction: {viscous: 0.05, coulomb: 0.1, coulomb_velocity: 0.01}
      torque_limit: 10.0
      gear_ratio: 100.0
      counts_per_rev: 4096
    hold: {position: 0.2, kp: 400.0, kd: 8.0}
  j8:
    body: {mass: 0.4, com: [0.0, 0.0, 0.0], inertia: [0.000144, 0.000144, 0.000144, 0, 0, 0]}
    friction: {viscous: 0.02, coulomb: 0.02, coulomb_velocity: 0.01}
    motor: *wrist_motor
    hold: {position: 0.5, kp: 400.0, kd: 8.0}
  j9:
    body: {mass: 0.3, com: [0.0, 0.0, 0.0], inertia: [0.000075, 0.000075, 0.000075, 0, 0, 0]}
    friction: {viscous: 0.02, coulomb: 0.02, coulomb_velocity: 0.01}
    motor: *wrist_motor
    hold: {position: 0.3, kp: 400.0, kd: 8.0}
  # End effector, tracked by the controller (links 10 and 11 of the paper).
  # Motors: 100:1 gearhead, 4096 counts/rev on the motor shaft → 1.5e-5 rad per count at the
  # joint. Rotor 3e-6 kg·m² → 0.03 kg·m² reflected: with the paper's kd = 10–12 N·m·s/rad and a
  # 1 kHz loop, kd·T/J must stay well below 1 for the sampled velocity loop to be stable.
  # Gearbox friction ~0.05 N·m Coulomb + 0.02 N·m·s/rad viscous at the output; 5 N·m peak.
  # Transmissions (Spong, eqs 6–9): cable/torsion-shaft compliance, ~5 % structural damping.
  j10:  # pivot gimbal ring, 50 g
    body: {mass: 0.05, com: [0.0, 0.0, 0.0], inertia: [2.88e-6, 2.88e-6, 2.88e-6, 0, 0, 0]}
    friction: {viscous: 0.002, coulomb: 0.005, coulomb_velocity: 0.01}  # pivot bearings
    motor: &ee_motor
      inertia: 0.03
      friction: {viscous: 0.02, coulomb: 0.05, coulomb_velocity: 0.01}
      torque_limit: 5.0
      gear_ratio: 100.0
      counts_per_rev: 4096
    # K = 30 N·m/rad: cable drive; with J_link ≈ 3.4e-3 kg·m² (instrument about the pivot) the
    # locked-rotor mode is √(K/J) ≈ 94 rad/s (15 Hz); D gives ζ ≈ 0.05.
    transmission: {stiffness: 30.0, damping: 0.03}
    hold: {position: 0.0}
  j11:  # the instrument itself: 5 mm shaft + jaw, 120 g, centre of mass 0.15 m down the shaft,
        # 2 mm off-axis (the jaw); roll inertia 2e-5 kg·m²: shaft and jaw (~2e-6) plus the roll
        # stage's output capstan (r ≈ 12 mm, 0.25 kg·cm²) that turns with it
    body: {mass: 0.12, com: [0.002, 0.0, 0.15], inertia: [7.29e-4, 7.29e-4, 2.0e-5, 0, 0, 0]}
    friction: {viscous: 0.0005, coulomb: 0.002, coulomb_velocity: 0.01}  # trocar seal, roll
    motor: *ee_motor
    # K = 2 N·m/rad: capstan cable in series with the tube's torsion (~7 N·m/rad for a 0.4 m,
    # 5/4 mm steel tube); J_link ≈ 2.05e-5 kg·m² → √(K/J) ≈ 312 rad/s (50 Hz), ζ ≈ 0.05.
    # (The fastest mode sets the RK4 step: ω·h = 0.03 at h = 0.1 ms keeps energy drift < 1e-6.)
    transmission: {stiffness: 2.0, damping: 6.4e-4}
    hold: {position: 0.0}

scenario:
  gravity: [0.0, 0.0, -9.81]   # world z up; with the hold pose the instrument points 27° off
                               # vertical into the abdomen and joint 10's axis is near horizontal
  hold_mode: locked            # locked | pd (active joints 1–3, 7–9 then run their own PD)
  passive: locked              # locked | braked (joints 4–6 free on their brakes, measured)
  tracked: [10, 11]

sensors:
  noise_counts: 0.0   # Gaussian encoder noise [counts]; quantisation is always on
  seed: 42
  passive_counts_per_rev: 1048576  # passive joints' joint-side absolute encoders (20 bit)

integration:
  control_period: 0.001   # 1 kHz ZOH of U and sampling of the encoders
  substeps: 10            # RK4 steps per period: h = 0.1 ms, ω·h ≤ 0.03 for the fastest mode

# u_d of eq (1); none by default (free-space tracking). Examples:
#   - {type: sinusoid, joint: 10, amplitude: 0.05, frequency: 0.7, phase: 0.0}
#   - {type: payload, mass: 0.02, start: 6.0, point: [0.0, 0.0, 0.0]}     # grasped tissue
#   - {type: contact, point: [0, 0, 0], anchor: [0.70, -0.16, -0.63], normal: [0, 0, 1],
#      stiffness: 300.0, damping: 2.0}                                    # tissue surface
disturbances: []
