# A user study of the Quiz robot (docs/user-study.md): hmarl serve configs/studies/quiz_pilot.yaml
#
# The paper's two hypotheses (section 5): a robot that only speaks is perceived as performing worse than one that
# also gestures, and one that does not learn to coordinate speech and gesture worse than one that learns. The
# conditions share one verbal policy, the shipped joint learner's, so that they differ in their gestures alone.
# The game is the Quiz shortened to one round of one question (configs/domains/quiz_short.yaml), so that a whole
# participant takes about 13 minutes, and the policy was trained under it (checkpoints/quiz_short_joint)
# with the paper's reading. In simulation under that reading, the joint table does not beat the hand-coded
# gestures (-33.4 %, docs/user-study.md, "The conditions in simulation"): hypothesis 2 is tested with a learner
# not shown to be better. Paths are relative to this file.
title: Play a quiz with a robot
consent: |
  This study is about how robots should combine speech and gestures. You will play short quiz games with a
  simulated robot: it speaks and gestures, you type your replies and pick a gesture of your own. After each game
  you answer a few questions about it.

  We store what you type, the gestures you pick, your answers and their times (to the second), under a random
  token; nothing else about you. The robot will ask for your name: give a made-up first name, which the page
  offers, and type nothing else that identifies you (e-mail addresses and phone numbers are removed from the
  data in any case). You can withdraw at any time with the button at the bottom of every page: everything you
  gave is then deleted.
conditions:
  learnt: {run: ../../checkpoints/quiz_short_joint}
  handcoded: {run: ../../checkpoints/quiz_short_joint, gestures: handcoded, handcoded: ../baselines/quiz_handcoded_gestures.yaml}
  verbal_only: {run: ../../checkpoints/quiz_short_joint, gestures: verbal_only}
  online: {run: ../../checkpoints/quiz_short_joint, online: true}
length: {rounds: 1, questions: 1}   # checked against each condition's domain
reading: default                    # checked against each condition's run
# games: 4                # per participant; by default one per condition
order: counterbalanced    # a balanced Latin square over the conditions
practice: learnt          # one practice game first, marked practice in the data
questionnaire:
  points: 5
  source: >-
    Godspeed questionnaire, perceived intelligence (Bartneck, Kulic, Croft and Zoghbi, 2009, International Journal
    of Social Robotics 1(1)), its five items as published; `performance` and `fit` are our own items, after the
    paper's 'perceived performance'
  items:
    - {name: performance, text: "How well did the robot play this game?", low: very badly, high: very well}
    - {name: fit, text: "The robot's gestures went with what it said.", low: strongly disagree, high: strongly agree}
    - {name: competent, text: "The robot was ...", low: incompetent, high: competent}
    - {name: knowledgeable, text: "The robot was ...", low: ignorant, high: knowledgeable}
    - {name: responsible, text: "The robot was ...", low: irresponsible, high: responsible}
    - {name: intelligent, text: "The robot was ...", low: unintelligent, high: intelligent}
    - {name: sensible, text: "The robot was ...", low: foolish, high: sensible}
  attention:
    - {name: attention, text: "To show that you read this, choose the middle point.", low: first, high: last, expect: 3}
completion_code: HMARL-QUIZ-PILOT
return_code: HMARL-QUIZ-RETURN  # shown to one who withdraws or whose session expired
collect: [replies, gestures, answers, times]  # what the study keeps (docs/user-study.md, "Data protection")
arrival: token            # or, recruited on Prolific: arrival: link and platform: prolific
idle_minutes: 60
seed: 0
speech: true
