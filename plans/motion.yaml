# Motion-level settings (foon_drake/motion/config.py).  SI units.
trajopt:
  control_points: 8             # B-spline control points per free segment (order 4)
  collision_samples: 16         # interior path samples with MinimumDistanceLowerBoundConstraint
  clearance_margin: 0.004       # m, the optimiser keeps the workcell's clearance (plans/workcell.yaml) + this
  influence_offset: 0.02        # m, distances below that minimum + this enter the constraint
  major_iterations: 100         # SNOPT "Major iterations limit" (its time limit is ignored)
  max_duration: 6.0             # s, the optimiser's duration bounds
  min_duration: 0.05
  retries: 2                    # re-solves with constraints added where the dense check collides
  try_line: true                # also time + check the joint-space line; keep the faster valid path
timing:
  gridpoints: 120               # TOPPRA grid points per segment (at least)
  limit_margin: 0.995           # TOPPRA plans with limits x this (the profile overshoots a little between grid points)
  friction_safety: 0.5          # carried loose parts: horizontal TCP accel <= safety x mu x (g + a_z)
  friction_polygon_sides: 8
  gravity: 9.81
checks:
  max_tcp_step: 0.005           # m, TCP travel between collision samples
  limit_tolerance: 0.01         # relative overshoot of velocity/acceleration limits accepted
  contact_tolerance: 0.0005     # m, penetration accepted where a held block meets its support
                                # (every other pair keeps the workcell's clearance.check)
  endpoint_tolerance: 1.0e-6    # rad
  time_step: 0.002              # s, sampling of velocity and acceleration
candidates:
  ik_random_seeds: 1            # IK clearance: plans/workcell.yaml (clearance.check + ik_margin)
  hold_height: 0.10             # m above the stack top where the first arm waits in a switch
  hold_offset: 0.10             # m sideways (towards the holding arm) for that waiting pose
output:
  rate_hz: 100
continuous:                     # the arm stops only where the gripper opens or closes (motion/continuous/fusing.py)
  enabled: true                 # fuse each run of arm segments between gripper events into one timed path
  corridor_height: 0.04         # m above a grasp / place pose: below it the TCP keeps to the pose's vertical line
  corridor_tolerance: 0.002     # m, the largest horizontal distance from that line there
  blend_radius: 0.3             # rad (joint space), the largest corner blend on a free segment
  control_spacing: 0.02         # rad (joint space) between the fused B-spline's control points
  link_steps: true              # two-arm schedule: from one step's release straight to the next grasp (motion/continuous/links.py)
  optimise_runs: true           # each fused run re-shaped by one min-time trajectory optimisation (motion/continuous/whole_run.py)
  run_control_points: 16        # its B-spline's control points (order 4)
  run_collision_samples: 24     # its clearance constraints, between the corridors
  run_tcp_samples: 12           # its constraints on the TCP's speed and acceleration (ABB's limits, motion/segment/tcp_constraint.py)
  run_major_iterations: 40      # its SNOPT "Major iterations limit" (the result is re-timed and checked anyway)
