# ROS 1 amcl parameters under the node name, with a beam model whose weights sum to 1 and a
# corrected omnidirectional motion model. Written for sievemcl's tests.
amcl:
  min_particles: 300
  max_particles: 3000
  kld_err: 0.02
  kld_z: 2.33
  laser_model_type: beam
  laser_z_hit: 0.8
  laser_z_short: 0.1
  laser_z_max: 0.05
  laser_z_rand: 0.05
  laser_sigma_hit: 0.15
  odom_model_type: omni-corrected
  odom_alpha1: 0.05
  odom_alpha2: 0.05
  odom_alpha3: 0.1
  odom_alpha4: 0.05
  odom_alpha5: 0.02
  base_frame_id: base_footprint
  # Not an amcl parameter: reported as unknown.
  laser_topic: front_scan
