# An invalid value: the error must name the key and this file.
amcl:
  ros__parameters:
    min_particles: 500
    pf_err: 1.5
