# Produced by: twmr-drake synthesize --objective roa --profile envelope --seed 0 --states 256 --states-seed 0 --rules symmetric --validation-states 16 --noise-seeds 5 --push-trials 10 --certificate-tol 0.05 --baselines flc,linear_k,linear_2k,lqr,ftpc
# roa: settled fraction 0.761719, score 0.760114 (trial 149 of 150; settled fractions: paper FLC 0, LQR 0.761719) under the 'envelope' search profile (twmr_drake/analysis/synthesis.py).
ranges: [0.9765738146574555, 0.533849486353836, 0.7812467203945633, 4.707845035802248]
output_parameters: [31.250048555486075, 25.720223686433897, 27.419440802644672, 18.518646926392833,
  1.103246315102588, -3.422481011976842, -2.989983228833921, -10.361962411059437]
