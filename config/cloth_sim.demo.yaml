# cloth_node on the built-in hula dancer (the default): no mocap, no ROS install needed.
#   cloth_node --ros-args --params-file config/cloth_sim.demo.yaml
# Every parameter with its unit and range: `cloth_node --print-parameters`.
/**:
  ros__parameters:
    skeleton:
      source: demo          # the procedural dancer, also published on /tf
      fixed_frame: world
    demo:
      tempo_bpm: 80.0       # a typical hula tempo [beats/min]
      publish_tf: true
    sim:
      rate_hz: 60.0         # frames simulated and published per second [Hz]
      dt: 0.0               # 0 = substep from the stability bound
    integrator: fb_euler
    cloth:
      material: cotton      # writes cloth.*_stiffness and cloth.mass from the fabric
      damping: 0.05
    collision:
      stiffness: 500.0      # [N/m]
      friction: 0.3
    garment:
      columns: 48
      rows: 20
