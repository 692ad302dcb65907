# The loop of the 2-RPR of two_rpr.urdf (the worked example of
# docs/guide/robots.md), in the format of Gepetto's example-parallel-robots;
# planar_pm's own keys sit under planar_pm:, which Gepetto's loader ignores.
# [loops]
closed_loop: [[effector, leg2_tip]]   # the two frames at the cut pin E coincide
type: [3d]                            # 3d: their origins coincide, rotation free (a revolute cut)
name_mot: [leg1_slider, leg2_slider]  # the actuated joints, in the order of q_a
# [/loops]
# [planar_pm]
planar_pm:
  task_frame: effector                # the task is the pose of this frame ...
  task_coordinates: [x, "y"]          # ... its origin's x and y [m] ("y" quoted: YAML 1.1 reads y as yes)
  gravity: [0.0, -9.81, 0.0]          # [m/s^2]: the plane xy stands upright
  home: [0.3, 0.4]                    # a task pose inside the workspace [m]
  home_configuration: {leg1_pivot: 0.93, leg1_slider: 0.5, leg2_pivot: 2.21, leg2_slider: 0.5}
# [/planar_pm]
