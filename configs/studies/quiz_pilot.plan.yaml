# The pilot study's pre-registration (docs/user-study.md, "Pre-registration"), in the one plan schema of
# hmarl.registration that `hmarl study --plan` reads too. `hmarl results configs/studies/quiz_pilot.yaml` reads it
# from beside the study file and reports by it; `hmarl results ... --power` prints its power table.
title: the paper's two hypotheses, asked of people (section 5)
registered: "2026-12-22"
run:
  study: quiz_pilot.yaml
  # the planned number analysed: d_z = 0.5 at 80 % power, one-sided paired t at alpha 0.05/2 (Holm's first
  # step over the 2 primary hypotheses) needs 34; Wilcoxon's test, at its efficiency 3/pi, 36
  participants: 36
  scales:
    # Godspeed perceived intelligence, the mean of its five items (Bartneck et al. 2009); alpha reported
    perceived_intelligence: [competent, knowledgeable, responsible, intelligent, sensible]
  exclude: [failed attention check, did not finish every game and questionnaire]
alpha: 0.05
multiplicity: holm
stopping: "none: recruitment stops at 36 analysed participants, and no test is looked at before"
families:
  primary: [H1, H2]
  exploratory: [E1]
hypotheses:
  H1:
    claim: a robot that only speaks is perceived as less intelligent than one that also gestures (hand-coded)
    kind: greater
    test: wilcoxon
    compare: [handcoded, verbal_only]
    under: perceived_intelligence
  H2:
    claim: a robot that learnt to coordinate its gestures is perceived as more intelligent than the hand-coded one
    kind: greater
    test: wilcoxon
    compare: [learnt, handcoded]
    under: perceived_intelligence
  E1:
    claim: the robot that learns online is perceived as more intelligent than the one that learnt offline
    kind: greater
    test: wilcoxon
    compare: [online, learnt]
    under: perceived_intelligence
