# The generalisation study (README: Arches never seen): a family of arches drawn around the fixed arch of
# params.yaml, in three disjoint seed sets. Ranges: guidewire.family.anatomy (types: Madhwal et al. 2008;
# bovine forms and shares: Layton et al. 2006, Pop and Safian). mm, degrees.
family:
  type_weights: {I: 1.0, II: 1.0, III: 1.0}      # every type as often
  drop_lcca_diameters:                           # BCT origin below the arch top, in LCCA diameters
    I: [0.3, 1.0]
    II: [1.0, 2.0]
    III: [2.0, 3.0]
  variant_shares:                                # the two bovine forms; the rest are ordinary. The committed
    common_origin: 0.0                           #   study's family (its whole bovine share as the rarer form);
    lcca_from_bct: 0.25                          #   by angiogram shares: common_origin 0.25, lcca_from_bct 0.07
  arch_radius_mm: [24.0, 36.0]                   # phantom: 30
  aorta_diameter_mm: [15.0, 21.0]                # phantom: 18
  branch_diameter_scale: [0.85, 1.15]
  direction_jitter_deg: 8.0
  branch_gap_mm: [3.0, 15.0]                     # wall between neighbouring openings on the arch
  min_lsa_angle_deg: 40.0
sets:                                            # disjoint seed ranges
  training: {first_seed: 0, count: 200}
  selection: {first_seed: 100000, count: 20}     # checkpoint choice
  test: {first_seed: 200000, count: 100}         # never used before the final evaluation
observation:                                     # the tracking observation (guidewire.family.env)
  tracking_points: 5                             # the tip and 4 points back along the wire
  tracking_spacing_mm: 10.0
  box_low_mm: [-150.0, -15.0]                    # normalisation box around the insertion point: holds
  box_high_mm: [60.0, 245.0]                     #   every training arch (checked when training starts)
  route_ahead_mm: [10.0, 20.0, 30.0, 40.0]       # the roadmap: route points this far ahead of the tip along the path ([]: none)
generalists:                                     # trained on the training arches, chosen on the selection arches
  controllers: {generalist_baseline: baseline, generalist_quality: quality}   # name: reward of params.yaml
  train_seed: 0
  total_steps: 200000
  eval_freq: 20000
  eval_episodes: 60                              # 3 per selection arch
  force_curriculum:                              # quality: 4x the paper's force weight from 1e5 steps on
    from_step: 100000                            #   (README: A force curriculum; Three training seeds)
    force_scale: 4.0
test:                                            # the final evaluation, on the test arches
  episodes_per_arch: 10                          # 100 arches x 10 = 1000 episodes per controller
  seed_offset: 3000000
  rerun_arches: 4
  fixed_arch_seed: 0                             # the fixed-arch controllers evaluated beside: training seed 0
reachability:                                    # proof that every branch of every arch can be reached
  sets: [training, selection, test]
  max_attempts: 40                               # the plain heuristic, then 39 attempts with random detours
