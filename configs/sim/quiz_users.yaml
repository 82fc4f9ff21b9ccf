# The multimodal user simulation of section 3 for the Quiz domain.
# Acts and gestures are those of configs/domains/quiz.yaml; the file is validated against that domain.
domain: ../domains/quiz.yaml

recognition:
  speech_error: 0.2        # the paper's equally distributed 20 % speech and gesture recognition error rate
  gesture_error: 0.2
  good_confidence: [6, 2]  # Beta(alpha, beta) of a correct recognition's confidence score
  bad_confidence: [2, 6]   # ... and of a wrong one

# P(user verbal act | system verbal act). Two entries are the Quiz extension's (`quiz:` below), resolved per user
# and question:
#   answer   -> answer_correct or answer_incorrect, by the user's ability (with or without the choices shown)
#   feedback -> feedback_correct or feedback_incorrect, by the robot's accuracy
verbal_responses:
  default: {ack: 1.0}
  Salutation(Greeting): {name: 0.95, ack: 0.05}
  Request(Name): {name: 0.97, ack: 0.03}
  Apology(Name): {name: 0.97, ack: 0.03}
  Confirm(Name): {yes: 0.9, no: 0.1}
  Request(PlayGame): {yes: 0.9, no: 0.1}
  Apology(PlayGame): {yes: 0.9, no: 0.1}
  Confirm(PlayGame): {yes: 0.9, no: 0.1}
  Request(Asker): {robot_asks: 0.5, user_asks: 0.5}
  Confirm(Asker): {yes: 0.9, no: 0.1}
  Request(KeepPlaying): {yes: 0.6, no: 0.4}
  Confirm(KeepPlaying): {yes: 0.85, no: 0.15}
  Request(StopPlaying): {yes: 0.3, no: 0.7}
  Confirm(StopPlaying): {yes: 0.9, no: 0.1}
  Request(GameFun): {yes: 0.75, no: 0.25}
  Provide(Question): {answer: 0.7, dont_know: 0.3}
  Provide(Answers): {answer: 0.92, dont_know: 0.08}
  Request(Answer): {answer: 0.85, dont_know: 0.15}
  Apology(Answer): {answer: 0.85, dont_know: 0.15}
  Feedback(IncorrectAnswer): {answer: 0.8, dont_know: 0.2}
  Confirm(Answer): {yes: 0.85, no: 0.15}
  Request(Question): {question_with_answers: 0.7, question_without_answers: 0.3}
  Apology(Question): {question_with_answers: 0.8, question_without_answers: 0.2}
  Confirm(Question): {yes: 0.9, no: 0.1}
  Request(Answers): {answers_given: 0.95, ack: 0.05}
  Provide(Answer): {feedback: 1.0}
  Request(CorrectAnswer): {answer_given: 0.95, ack: 0.05}

# P(user gesture | system gesture), used when the user does not make its own preferred gesture.
# `same` stands for the robot's gesture: the user mirrors it.
gesture_responses:
  default: {None: 0.6, Wait: 0.2, same: 0.2}
  Hello: {Hello: 0.5, HandShake: 0.2, None: 0.3}
  Bye: {Bye: 0.6, HandShake: 0.1, None: 0.3}
  HandShake: {HandShake: 0.7, None: 0.3}
  NodYes: {NodYes: 0.4, None: 0.6}
  NodNo: {NodNo: 0.3, None: 0.7}

# Users differ. Each simulated user draws, when created, a value from each range below and, for every verbal
# action, a preferred gesture: the intuitive one (the convention most people share, which the hand-coded
# baseline also encodes) with the user's conformity, else one of its own from its situation's distribution
# (the speech act of the robot's utterance). Section 4: "While the hand-coded policy relies on intuitive
# combinations of verbal and non-verbal actions, users differ with respect to their individually preferred
# combinations."
users:
  conformity: [0.5, 0.9]
  intuitive_gestures: ../baselines/quiz_handcoded_gestures.yaml
  initiatives:              # per-turn probability of a user initiative where the domain allows it
    switch_role: [0.0, 0.08]
    stop: [0.0, 0.04]
  expressiveness: [0.6, 0.95] # probability of making one's preferred gesture rather than a reactive one
  names: [Charles, Anna, Kim, Lucia, Omar, Mei, Jonas, Priya, Tom, Sara]
  preferred_gestures:
    default: {None: 0.4, Wait: 0.2, OpenRightArm: 0.2, OpenLeftArm: 0.2}
    Salutation: {Hello: 0.5, HandShake: 0.3, OpenRightArm: 0.2}
    Request: {OpenRightArm: 0.4, OpenLeftArm: 0.3, Thinking: 0.3}
    Confirm: {NodYes: 0.6, Thinking: 0.4}
    Accept: {NodYes: 0.5, Success: 0.3, OpenLeftArm: 0.2}
    Provide: {Thinking: 0.4, ScratchingHead: 0.3, Wait: 0.3}
    Feedback: {Success: 0.4, NodYes: 0.3, Failure: 0.3}
    Express: {Success: 0.5, OpenRightArm: 0.3, Failure: 0.2}
    Apology: {NodNo: 0.4, ScratchingHead: 0.3, Wait: 0.3}
    Classify: {Thinking: 0.6, Wait: 0.4}
    Retrieve: {Thinking: 0.5, Wait: 0.5}

# The Quiz extension: what only a domain of questions and answers has (docs/simulator-format.md).
quiz:
  questions: questions.yaml
  new_question_when: {QuestionState: unasked}         # a question of the bank is drawn when one is started
  choices_shown_when: {QuestionState: [askedWithAnswers, reaskedWithAnswers]}   # the user has seen the choices
  p_correct_with_answers: [0.5, 0.9]     # a user's chance of answering right, with the choices shown ...
  p_correct_without_answers: [0.2, 0.6]  # ... and without them (drawn per user from these ranges)
  robot_accuracy:       # how often the robot's own answer is right when the user asks (its knowledge, not recognition)
    with_answers: 0.85
    without_answers: 0.6
