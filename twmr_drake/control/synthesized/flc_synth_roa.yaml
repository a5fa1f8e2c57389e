# flc_synth_roa: the winner of the default region-of-attraction search (issue 14), shipped as a
# named controller (control/registry.py).  Its training fraction is the roa below (256 states
# uniform in analysis/synthesis.py ROA_BOX_HALF_WIDTHS, 8 s runs, default budget 150 trials,
# sampler seed 0); it is not held-out evidence (docs/synthesis/ has that).
# Produced by: twmr-drake synthesize --objective roa --profile envelope --seed 0 --states 256 --states-seed 0 --rules symmetric
# roa: settled fraction 0.761719, score 0.760789 (trial 110 of 150; settled fractions: paper FLC 0, LQR 0.761719) under the 'envelope' search profile (twmr_drake/analysis/synthesis.py).
ranges: [1.0492334228548894, 0.6163354373891398, 0.8664465823605945, 6.2946717226089755]
output_parameters: [40.575206836027434, 19.04134751719144, 19.01677121999984, 15.311707693376789,
  4.215058080079956, 2.266108922400946, -1.0469139572400792, -10.038224202324422]
