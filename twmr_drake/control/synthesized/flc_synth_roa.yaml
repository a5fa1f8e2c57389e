# flc_synth_roa: the winner of the default region-of-attraction search (issue 14), shipped as a
# named controller (control/registry.py).  Its training fraction is the roa below (256 states
# uniform in analysis/synthesis.py ROA_BOX_HALF_WIDTHS, 8 s runs, default budget 150 trials,
# sampler seed 0); it is not held-out evidence.
# Produced by: twmr-drake synthesize --objective roa --profile envelope --seed 0 --states 256 --states-seed 0 --rules symmetric
# roa = 0.652344 (trial 120 of 150; paper FLC 0, LQR 0.761719) under the 'envelope' search profile (twmr_drake/analysis/synthesis.py).
ranges: [0.4526531577309515, 0.3088051492104596, 0.55804802533293, 0.21428806379650123]
output_parameters: [24.479712050946887, 20.069437817467673, 24.936340850187932, 17.734845078460026,
  31.122145116835313, 18.960056748511434, 16.299306604288375, 6.202838812434237]
