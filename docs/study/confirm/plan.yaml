# The pre-registered confirmation of the exploratory study (docs/study.md, "A pre-registered confirmation").
# Written and committed alone, before any of its runs; `hmarl study --plan docs/study/confirm/plan.yaml` runs
# exactly this (it refuses the file if it differs from its commit), and study.json records its sha256 and commit.
title: the table's gain under unrelated preferences, and its tie with the file under reply-driven gestures
registered: "2026-12-22"
# Why these: the exploratory study (docs/study/study.json, seeds 0-9; docs/study/seeds30, seeds 0-29) found
# under `individual` (defined after the first result was seen) the joint table above the hand-coded file and
# above the fair fixed baseline, and under `response` (defined before any result) the table tied with the file
# and below the fair baseline. This plan tests those four findings on 30 seeds that no study has used.
run:
  domain: quiz
  readings: [individual, response]
  learners: [tabular_joint, tabular_handcoded, tabular_population]
  seeds: 100-129          # never used before: every earlier study ran seeds 0-29
  episodes: 10000         # the exploratory study's, the paper's Figure 2
  oracle: false           # no hypothesis is about the oracle
# The network (neural_joint against neural_handcoded) is not in this plan: 30 seeds of the two neural learners
# take about ten CPU-hours on the 2-core machine this runs on, beyond this confirmation's budget; a plan of its
# own registers it.
alpha: 0.05
multiplicity: holm        # within each family
stopping: "none: all 30 seeds of every learner run, and no result is looked at before they have"
families:
  primary: [H1, H2, H3]
  secondary: [H4]
hypotheses:
  H1:
    claim: under individual preferences the joint table earns more reward than the population-fixed gestures
    kind: greater
    test: paired_t
    compare: [tabular_joint, tabular_population]
    under: individual
  H2:
    claim: under individual preferences the joint table earns more reward than the hand-coded gestures
    kind: greater
    test: paired_t
    compare: [tabular_joint, tabular_handcoded]
    under: individual
  H3:
    claim: under reply-driven gestures the joint table and the hand-coded gestures are equivalent within 8 %
    kind: equivalent
    test: tost
    margin: 8.0
    compare: [tabular_joint, tabular_handcoded]
    under: response
  H4:
    claim: under reply-driven gestures the joint table earns less reward than the population-fixed gestures
    kind: less
    test: paired_t
    compare: [tabular_joint, tabular_population]
    under: response
