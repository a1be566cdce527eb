# Every real log of the shared data that has a map, for `sievemcl accuracy suites/real.yaml`
# (docs/real_data.md, "The accuracy suite"). Paths are relative to the data root: --data,
# $SIEVEMCL_DATA, else ../shared/data beside the repository.
name: real
seeds: [1, 2, 3]
init: [global]
configs:
  default: {}
amcl_peer: true
quick_first: 600
logs:
  - name: wean-robotdata1
    log: cmu_wean_hall/robotdata1.log.gz
    map: cmu_wean_hall/wean.dat.gz
    reference: {wean: cmu_wean_hall/reference/robotdata1.txt}
  # No reference exists for robotdata3: run and timed, not scored.
  - name: wean-robotdata3
    log: cmu_wean_hall/robotdata3.log.gz
    map: cmu_wean_hall/wean.dat.gz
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
