# The paper's question on real data: does the sieve help in real buildings, with people and
# furniture the map lacks? Beam selection (amcl's stride, the sieve at several d, 0.7 the
# default among them, so that the table shows its best d, and the distance filter) × model
# (beam, likelihood field) over every building with a reference, seed 1, global localization.
# `sievemcl accuracy suites/paper_question.yaml` (docs/real_data.md, "The accuracy suite").
name: paper_question
seeds: [1]
init: [global]
amcl_peer: true
quick_first: 600
configs:
  beam-stride: [laser_model_type=beam, beam_selection=stride]
  beam-sieve-0.3: [laser_model_type=beam, beam_selection=sieve, sieve_distance=0.3]
  beam-sieve-0.5: [laser_model_type=beam, beam_selection=sieve, sieve_distance=0.5]
  beam-sieve-0.7: [laser_model_type=beam, beam_selection=sieve, sieve_distance=0.7]
  beam-sieve-1.0: [laser_model_type=beam, beam_selection=sieve, sieve_distance=1.0]
  beam-distance-filter: [laser_model_type=beam, beam_selection=distance_filter]
  lf-stride: [laser_model_type=likelihood_field, beam_selection=stride]
  lf-sieve-0.3: [laser_model_type=likelihood_field, beam_selection=sieve, sieve_distance=0.3]
  lf-sieve-0.5: [laser_model_type=likelihood_field, beam_selection=sieve, sieve_distance=0.5]
  lf-sieve-0.7: [laser_model_type=likelihood_field, beam_selection=sieve, sieve_distance=0.7]
  lf-sieve-1.0: [laser_model_type=likelihood_field, beam_selection=sieve, sieve_distance=1.0]
  lf-distance-filter: [laser_model_type=likelihood_field, beam_selection=distance_filter]
logs:
  - name: wean-robotdata1
    log: cmu_wean_hall/robotdata1.log.gz
    map: cmu_wean_hall/wean.dat.gz
    reference: {wean: cmu_wean_hall/reference/robotdata1.txt}
  - name: mit-csail
    log: slam2d/mit-csail/mit-csail.sort.bag
    map: slam2d/mit-csail/map.yaml
    reference: {tum: slam2d/mit-csail/reference.tum, valid: slam2d/mit-csail/reference_valid.txt}
    relations: slam2d/mit-csail/mit-csail.relations
  - name: intel
    log: slam2d/intel/intel.sort.bag
    map: slam2d/intel/map.yaml
    reference: {tum: slam2d/intel/reference.tum, valid: slam2d/intel/reference_valid.txt}
    relations: slam2d/intel/intel.relations
