# The pre-registered confirmation of the network's exploratory results (docs/study.md, "A pre-registered
# confirmation"). Written and committed alone, before any of its runs; `hmarl study --plan
# docs/study/confirm_network/plan.yaml` runs exactly this (it refuses the file if it differs from its commit), and
# study.json records its sha256 and commit.
title: the network's gain under unrelated preferences, and its tie with the file under reply-driven gestures
registered: "2026-12-22"
# Why these: the exploratory study (docs/study/study.json, seeds 0-9) found under `individual` the joint network
# above the hand-coded file on the same network (+42.9 %), and under `response` the two equivalent within 8 %
# (+1.6 %). The network's fair fixed baseline, its hand-coded learner with the population-fixed gestures
# (`neural_population`), was defined and fixed for an exploratory run (docs/study.md) before this plan, and had
# not run when this plan was committed; H2 and H4 are the table's confirmed H1 and H4, asked of the network.
run:
  domain: quiz
  readings: [individual, response]
  learners: [neural_joint, neural_handcoded, neural_population]
  seeds: 100-129          # never used by a neural learner, the table's confirmation's seeds
  episodes: 10000         # the exploratory study's, the paper's Figure 2
  oracle: false           # no hypothesis is about the oracle
alpha: 0.05
multiplicity: holm        # within each family
stopping: "none: all 30 seeds of every learner run, and no result is looked at before they have"
families:
  primary: [H1, H2, H3]
  secondary: [H4]
hypotheses:
  H1:
    claim: under individual preferences the joint network earns more reward than the hand-coded gestures on the same network
    kind: greater
    test: paired_t
    compare: [neural_joint, neural_handcoded]
    under: individual
  H2:
    claim: under individual preferences the joint network earns more reward than the population-fixed gestures on the same network
    kind: greater
    test: paired_t
    compare: [neural_joint, neural_population]
    under: individual
  H3:
    claim: under reply-driven gestures the joint network and the hand-coded gestures on the same network are equivalent within 8 %
    kind: equivalent
    test: tost
    margin: 8.0
    compare: [neural_joint, neural_handcoded]
    under: response
  H4:
    claim: under reply-driven gestures the joint network earns less reward than the population-fixed gestures on the same network
    kind: less
    test: paired_t
    compare: [neural_joint, neural_population]
    under: response
