# The loop of the 2-RPR of two_rpr_6d.urdf (docs/guide/robots.md, "Cut
# through a body: a 6d loop"): the robot of two_rpr.yaml, its loop cut
# through leg 2's rod instead of at the pin E.
# [loops]
closed_loop: [[leg2_cut_inner, leg2_cut_outer]]   # the two frames at the cut in leg 2's rod ...
type: [6d]                                        # ... coincide, rotation too (the halves are welded)
name_mot: [leg1_slider, leg2_slider]              # the actuated joints, in the order of q_a
# [/loops]
# [planar_pm]
planar_pm:
  task_frame: effector                # as in two_rpr.yaml
  task_coordinates: [x, "y"]
  gravity: [0.0, -9.81, 0.0]          # [m/s^2]
  home: [0.3, 0.4]                    # [m]
  # two_rpr.yaml's, and the new joint pin_e = alpha_2 - alpha_1 = 2.21 - 0.93 [rad]
  home_configuration: {leg1_pivot: 0.93, leg1_slider: 0.5, pin_e: 1.28, leg2_pivot: 2.21, leg2_slider: 0.5}
# [/planar_pm]
