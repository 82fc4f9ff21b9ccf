# The Quiz domain of Cuayáhuitl & Dethlefs (section 3): a Nao robot plays Quiz games with a person.
#
# Variables are Table 1's, exactly; the four hidden ones are the simulated world's memory (which answer the
# user gave, how many questions were asked and answered correctly, how many rounds were played) and are seen by
# no subtask. Verbal actions are speech-act(parameter) pairs from footnote 4, non-verbal ones footnote 5's list.
# The hierarchy is a reconstruction (Figure 1 is not in the paper's text): see docs/quiz-domain.md.
# The format is described in docs/domain-format.md.
domain: quiz
description: Robot and user take turns asking multiple-choice quiz questions (Table 2 of the paper).

variables:
  Salutation: [none, greeting, withName, regreeting, closing]
  UserName: [unknown, filled, known]
  ConfScore: [null, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
  Confirmed: [null, no, yes]
  PlayGame: [unknown, no, yes, ready]
  Instructions: [unprovided, provided]
  Asker: [unknown, robot, user]
  QuizGame: [unplayed, playing, semiplayed, played, interrupted, keepPlaying, stopPlaying]
  GameFun: [unknown, no, yes]
  GameOver: [no, yes]
  GameInstructions: [unprovided, provided]
  QuestionState: [null, unknown, unasked, askedWithAnswers, askedWithoutAnswers, reaskedWithAnswers, reaskedWithoutAnswers, confirmed]
  AnswerState: [unanswered, unclassified, correct, incorrect, unknown]
  MaxQuestions: [no, yes]
  GameScore: [unknown, good, bad]
  GlobalGameScore: [null, unprovided, provided]
  ExpressedScore: [no, yes]
  UserAnswer: {values: [none, correct, incorrect], hidden: true}
  Asked: {values: [q0, q1, q2, q3], hidden: true}
  Correct: {values: [c0, c1, c2, c3], hidden: true}
  Rounds: {values: [r0, r1, r2], hidden: true}

confidence: ConfScore
no_gesture: None

# What a domain file that extends this one may shorten (`length`, docs/domain-format.md): two rounds of a game,
# three questions a round. Both counters are hidden, so a shorter game changes no subtask's state, only how many
# steps are left before the limit (configs/domains/quiz_short.yaml).
lengths: {rounds: Rounds, questions: Asked}

nonverbal_actions:
  Hello: waves hello with the right hand
  Bye: waves goodbye
  HandShake: offers a handshake
  NodYes: nods yes
  NodNo: shakes the head
  Success: raises both arms in triumph
  Failure: drops the head and shoulders
  OpenRightArm: opens the right arm towards the user
  OpenLeftArm: opens the left arm towards the user
  SitDown: sits down
  StandUp: stands up
  SeatedWithExtendedLegs: sits with extended legs
  SeatedWithCrossedLegs: sits with crossed legs
  Thinking: puts a hand to the chin, thinking
  ScratchingHead: scratches the head
  StandingWithCrossedArms: stands with crossed arms
  StandingWithArmsBack: stands with the arms behind the back
  StandingWithArmsHeadBack: stands with the hands behind the head
  Wait: waits, still
  None: makes no gesture

nonverbal_groups:
  calm: [Wait, None]
  open: [OpenRightArm, OpenLeftArm]
  greet: [Hello, HandShake, OpenRightArm, OpenLeftArm, StandUp]
  farewell: [Bye, HandShake, OpenRightArm, OpenLeftArm]
  positive: [NodYes, Success, OpenRightArm, OpenLeftArm]
  negative: [NodNo, Failure, ScratchingHead]
  pondering: [Thinking, ScratchingHead, Wait]
  postures: [SitDown, StandUp, SeatedWithExtendedLegs, SeatedWithCrossedLegs, StandingWithCrossedArms, StandingWithArmsBack, StandingWithArmsHeadBack]

# What a user can say; the simulator (configs/sim/quiz_users.yaml) gives their probabilities.
user_acts:
  name: "My name is {name}."
  yes: "Yes."
  no: "No."
  robot_asks: "You ask me."
  user_asks: "I want to ask you."
  answer_correct: "{choice}."
  answer_incorrect: "{choice}."
  dont_know: "I don't know."
  question_with_answers: "{question} Your choices are: {choices}."
  question_without_answers: "{question}"
  answers_given: "The choices are: {choices}."
  feedback_correct: "That is correct."
  feedback_incorrect: "That is wrong."
  answer_given: "The right answer was {answer}."
  switch_role: "Now I want to ask you."
  stop: "I want to stop playing."
  ack: "Okay."

# The user may take the initiative in a game: switch roles once a question is done, or stop at any turn (the
# paper's flexible sub-dialogues; the model transitions below then move control).
user_initiatives:
  # A switch comes between questions, as in Table 2 ("Good, that is correct." - "Now I want to ask you.").
  switch_role:
    when: {QuizGame: playing, QuestionState: confirmed}
    effects:
      - {set: {ConfScore: null, Confirmed: null}}
      - {when: {Asker: robot}, set: {Asker: user, QuizGame: interrupted}}
      - {when: {Asker: user}, set: {Asker: robot, QuizGame: interrupted}}
  stop:
    when: {QuizGame: playing}
    effects: {QuizGame: stopPlaying, ConfScore: null, Confirmed: null}

# Answers to a question, shared by the actions that ask one.
x-answers: &answer_responses
  answer_correct: {AnswerState: unclassified, UserAnswer: correct}
  answer_incorrect: {AnswerState: unclassified, UserAnswer: incorrect}
  dont_know: {AnswerState: unknown, UserAnswer: none}

verbal_actions:
  # Salutation
  Salutation(Greeting):
    say: "Hi, my name is NAO, what is your name?"
    effects: {Salutation: greeting}
    responses:
      name: {UserName: filled, Confirmed: null}
  Salutation(Name):
    say: "Nice to meet you {name}."
    effects: {Salutation: withName, UserName: known}
  Salutation(ContinuePlaying):
    say: "Great, another round then!"
    effects: {Salutation: regreeting}
  Salutation(Closing):
    say: "It was nice playing with you, see you soon. Bye!"
    effects: {Salutation: closing}
  # Request
  Request(Name):
    say: "What is your name?"
    responses:
      name: {UserName: filled, Confirmed: null}
  Request(PlayGame):
    say: "Do you want to play a Quiz game?"
    responses:
      yes: {PlayGame: yes, Confirmed: null}
      no: {PlayGame: no, Confirmed: null}
  Request(Asker):
    say: "Do you want to ask me questions or shall I ask you?"
    responses:
      robot_asks: {Asker: robot, Confirmed: null}
      user_asks: {Asker: user, Confirmed: null}
  Request(KeepPlaying):
    say: "Do you want to keep playing?"
    responses:
      yes: {QuizGame: keepPlaying, ConfScore: null}
      no: {QuizGame: stopPlaying, ConfScore: null}
  Request(GameFun):
    say: "Did you like playing the Quiz Game?"
    responses:
      yes: {GameFun: yes, ConfScore: null}
      no: {GameFun: no, ConfScore: null}
  Request(Question):
    say: "What is your question?"
    responses:
      question_with_answers: {QuestionState: askedWithAnswers, AnswerState: unanswered}
      question_without_answers: {QuestionState: askedWithoutAnswers, AnswerState: unanswered}
  Request(Answer):
    say: "What is your choice?"
    effects: &reask
      - {set: {AnswerState: unanswered, UserAnswer: none}}
      - {when: {QuestionState: askedWithAnswers}, set: {QuestionState: reaskedWithAnswers}}
      - {when: {QuestionState: askedWithoutAnswers}, set: {QuestionState: reaskedWithoutAnswers}}
    responses: *answer_responses
  Request(Answers):
    say: "What are the choices?"
    responses:
      answers_given: {QuestionState: reaskedWithAnswers}
  Request(CorrectAnswer):
    say: "Oh no. What was the right answer?"
    responses:
      answer_given: &question_done
        - {set: {QuestionState: confirmed}}
        - {when: {Asked: q0}, set: {Asked: q1}}
        - {when: {Asked: q1}, set: {Asked: q2}}
        - {when: {Asked: q2}, set: {Asked: q3, MaxQuestions: yes}}
  Request(ContinuePlaying):
    say: "Okay, ask me another question."
    effects: &next_question {QuestionState: unasked, AnswerState: unanswered, ConfScore: null, Confirmed: null, UserAnswer: none}
  Request(StopPlaying):
    say: "Shall we stop playing?"
    responses:
      yes: {QuizGame: stopPlaying, ConfScore: null}
      no: {Confirmed: no, ConfScore: null}
  # Apology: the robot asks again. The policy may choose it after a reply it understood well (at 0.7-0.9), so
  # its words ask for a repetition and do not claim a failure to understand (issue 39).
  Apology(Name):
    say: "Could you tell me your name once more?"
    responses:
      name: {UserName: filled, Confirmed: null}
  Apology(PlayGame):
    say: "Could you say that again? Do you want to play a Quiz game?"
    responses:
      yes: {PlayGame: yes, Confirmed: null}
      no: {PlayGame: no, Confirmed: null}
  Apology(Answer):
    say: "Could you say your choice once more?"
    effects: *reask
    responses: *answer_responses
  Apology(Question):
    say: "Sorry, could you repeat the question?"
    responses:
      question_with_answers: {QuestionState: reaskedWithAnswers, AnswerState: unanswered, Confirmed: null}
      question_without_answers: {QuestionState: reaskedWithoutAnswers, AnswerState: unanswered, Confirmed: null}
  Apology(IncorrectAnswer):
    say: "Oh, I got that one wrong."
    effects: *question_done
  Apology(GameFun):
    say: "I am sorry you did not enjoy it."
    effects: {GameOver: yes}
  Apology(Failure):
    say: "Sorry, I did not do very well this time."
    effects: {ExpressedScore: yes}
  # Confirm
  Confirm(Name):
    say: "Did you say {name}?"
    responses:
      yes: {UserName: known, Confirmed: yes}
      no: {UserName: unknown, Confirmed: no}
  Confirm(PlayGame):
    say: "So you want to play?"
    responses:
      yes: {Confirmed: yes}
      no: {PlayGame: unknown, Confirmed: no}
  Confirm(Asker):
    say: "So {asker} will ask the questions?"
    responses:
      yes: {Confirmed: yes}
      no: {Asker: unknown, Confirmed: no}
  Confirm(Answer):
    say: "Is your answer {choice}?"
    responses:
      yes: {Confirmed: yes}
      no: {AnswerState: unknown, UserAnswer: none, Confirmed: no}
  Confirm(Question):
    say: "Did you ask: {question}?"
    responses:
      yes: {Confirmed: yes}
      no: {QuestionState: unasked, Confirmed: no}
  Confirm(StopPlaying):
    say: "Do you really want to stop?"
    responses:
      yes: {Confirmed: yes, ConfScore: null}
      no: {QuizGame: keepPlaying, Confirmed: no, ConfScore: null}
  Confirm(KeepPlaying):
    say: "So you want to keep playing?"
    responses:
      yes: {Confirmed: yes, ConfScore: null}
      no: {QuizGame: stopPlaying, ConfScore: null}
  # Accept
  Accept(Play):
    say: "Great, let's play! One of us asks questions and offers possible answers. The other answers by selecting one of those answers."
    effects: {Instructions: provided}
  Accept(NoPlay):
    say: "Okay, maybe another time."
    effects: {GameOver: yes}
  Accept(Fun):
    say: "I am glad to hear that."
    effects: {GameOver: yes}
  Accept(NoFun):
    say: "Thank you for telling me. I will try to do better."
    effects: {GameOver: yes}
  Accept(Asker):
    say: "Let's do it like that."
    effects: {PlayGame: ready, ConfScore: null, Confirmed: null}
  # Accepting the user's stop does not end the dialogue: as in Table 2, the robot then asks about the game.
  Accept(StopPlaying):
    say: "Okay, let's stop here."
    effects: {Confirmed: yes}
  Accept(KeepPlaying):
    say: "Okay, let's keep playing!"
  # SwitchRole
  SwitchRole(Asker):
    say: "Let's swap roles."
    effects:
      - {when: {Asker: robot}, set: {Asker: user}}
      - {when: {Asker: user}, set: {Asker: robot}}
  # The robot names who asks in the next round (at the root): no model transition, which only the user
  # triggers (section 2: F "allows the user to navigate"; see docs/quiz-domain.md).
  SwitchRole(Question):
    say: "This time you ask me the questions."
    effects: {Asker: user}
  SwitchRole(Answer):
    say: "This time I will ask you the questions."
    effects: {Asker: robot}
  # Acknowledgement
  Acknowledgement(Name):
    say: "What a nice name!"
  Acknowledgement(PlayGame):
    say: "Okay."
  Acknowledgement(Asker):
    say: "Alright."
  Acknowledgement(GameInstructions):
    say: "Got it."
  Acknowledgement(Question):
    say: "Okay, let me see."
  Acknowledgement(Answer):
    say: "Okay."
  Acknowledgement(Answers):
    say: "Alright, those are the choices."
  Acknowledgement(CorrectAnswer):
    say: "Great, I got it right!"
    effects: &answered_correctly
      - *question_done
      - {when: {Correct: c0}, set: {Correct: c1}}
      - {when: {Correct: c1}, set: {Correct: c2}}
      - {when: {Correct: c2}, set: {Correct: c3}}
  Acknowledgement(IncorrectAnswer):
    say: "I see."
  Acknowledgement(StopPlaying):
    say: "Okay."
  Acknowledgement(KeepPlaying):
    say: "Okay!"
  # Provide
  Provide(Name):
    say: "My name is NAO."
  Provide(Play):
    say: "One of us asks questions and offers possible answers. The other answers by selecting one of those answers."
    effects: {Instructions: provided}
  Provide(GameInstructions):
    say: "The asker reads a question and its choices, and the other picks one of them."
    effects: {GameInstructions: provided}
  Provide(StartGame):
    say: "Let's start the game!"
    effects:
      - {set: {QuizGame: playing, QuestionState: unasked, AnswerState: unanswered, ConfScore: null, Confirmed: null,
               UserAnswer: none}}
      # A new round starts counting; a round the user's role switch interrupted goes on with its count.
      - when: {QuizGame: [unplayed, keepPlaying]}
        set: {MaxQuestions: no, GameScore: unknown, ExpressedScore: no, Asked: q0, Correct: c0}
  Provide(Question):
    say: "The question is: {question}"
    effects: {QuestionState: askedWithoutAnswers, AnswerState: unanswered}
    responses: *answer_responses
  Provide(Answers):
    say: "The question is: {question} Your choices are: {choices}. What is your choice?"
    effects:
      - {set: {AnswerState: unanswered}}
      - {when: {QuestionState: unasked}, set: {QuestionState: askedWithAnswers}}
      - {when: {QuestionState: [askedWithoutAnswers, askedWithAnswers]}, set: {QuestionState: reaskedWithAnswers}}
    responses: *answer_responses
  Provide(Answer):
    say: "My answer is {answer}."
    responses:
      feedback_correct: {AnswerState: correct}
      feedback_incorrect: {AnswerState: incorrect}
  Provide(CorrectAnswer):
    say: "The correct answer was {answer}."
    effects: *question_done
  Provide(GamePerformance):
    say: "You got {score} right."
    effects: &score
      - {when: {Correct: [c0, c1]}, set: {GameScore: bad}}
      - {when: {Correct: [c2, c3]}, set: {GameScore: good}}
  Provide(GlobalGameScore):
    say: "Altogether we answered {total} questions correctly."
    effects: {GlobalGameScore: provided}
  # Stop
  Stop(Question):
    say: "That was the last question of this round."
    effects:
      - {set: {GlobalGameScore: unprovided, GameInstructions: unprovided, ConfScore: null, Confirmed: null}}
      - {when: {Rounds: r0}, set: {Rounds: r1, QuizGame: semiplayed}}
      - {when: {Rounds: r1}, set: {Rounds: r2, QuizGame: played}}
  Stop(PlayGame):
    say: "Let's stop the game here."
    effects: {Confirmed: yes}
  # Feedback
  Feedback(CorrectAnswer):
    say: "Good, that is correct."
    effects: *answered_correctly
  Feedback(IncorrectAnswer):
    say: "That is not quite right. Do you have another choice?"
    effects: *reask
    responses: *answer_responses
  Feedback(Success):
    say: "Well done, that was a great round!"
    effects: {ExpressedScore: yes}
  Feedback(Failure):
    say: "That round was a bit hard."
    effects: {ExpressedScore: yes}
  Feedback(GamePerformance):
    say: "That makes {score} correct answers."
    effects: *score
  Feedback(Answer):
    say: "You said {choice}."
  # Express
  Express(Fun):
    say: "I had a lot of fun too!"
    effects: {GameOver: yes}
  Express(NoFun):
    say: "Oh, what a pity."
    effects: {GameOver: yes}
  Express(Success):
    say: "Hooray, we did great!"
    effects: {ExpressedScore: yes}
  Express(Failure):
    say: "Oh well, better luck next time."
    effects: {ExpressedScore: yes}
  Express(GamePerformance):
    say: "I think we played well."
  Express(GlobalGameScore):
    say: "What a game! Altogether we answered {total} correctly."
    effects: {GlobalGameScore: provided}
  Express(KeepPlaying):
    say: "I would love to play another round!"
  Express(Play):
    say: "I love playing quiz games!"
  # Classify
  Classify(Answer):
    say: "Let me check your answer..."
    effects:
      - {when: {UserAnswer: correct}, set: {AnswerState: correct}}
      - {when: {UserAnswer: incorrect}, set: {AnswerState: incorrect}}
  # Retrieve
  Retrieve(Question):
    say: "Here comes the next question."
    effects: *next_question
  Retrieve(Answer):
    say: "Let me think..."
    effects: {AnswerState: unclassified}
  Retrieve(Answers):
    say: "Let me think about the choices..."

x-low-confidence: &low_confidence [0.1, 0.2, 0.3, 0.4, 0.5]
x-before-round: &before_round [unplayed, keepPlaying, interrupted]

subtasks:
  root:
    id: [0, 0]
    description: greeting, name, confirmation, offer to play, instructions, who asks, game fun, closing
    variables: [Salutation, UserName, ConfScore, Confirmed, PlayGame, Instructions, Asker, QuizGame, GameFun, GameOver, GlobalGameScore]
    verbal: [Salutation(Greeting), Salutation(Name), Salutation(ContinuePlaying), Salutation(Closing), Request(Name),
             Request(PlayGame), Request(Asker), Request(KeepPlaying), Request(GameFun), Apology(Name), Apology(PlayGame),
             Apology(GameFun), Confirm(Name), Confirm(PlayGame), Confirm(Asker), Confirm(StopPlaying),
             Confirm(KeepPlaying), Accept(Play), Accept(NoPlay), Accept(Fun), Accept(NoFun), Accept(Asker),
             Accept(StopPlaying), Accept(KeepPlaying), SwitchRole(Asker), SwitchRole(Question), SwitchRole(Answer),
             Stop(PlayGame), Acknowledgement(Name),
             Acknowledgement(PlayGame), Acknowledgement(Asker), Acknowledgement(StopPlaying),
             Acknowledgement(KeepPlaying), Provide(Name), Provide(Play), Provide(GlobalGameScore), Express(Fun),
             Express(NoFun), Express(GlobalGameScore), Express(KeepPlaying), Express(Play)]
    nonverbal: [greet, farewell, positive, negative, pondering, postures, calm]
    children: [robot_asks, user_asks]
    terminal: {Salutation: closing}
    constraints:
      - when: {Salutation: none}
        verbal: [Salutation(Greeting)]
        nonverbal: [greet, calm]
      - when: {Salutation: greeting, UserName: unknown}
        verbal: [Request(Name), Apology(Name)]
        nonverbal: [open, pondering, calm]
      - when: {Salutation: greeting, UserName: filled}
        verbal: [Confirm(Name)]
        nonverbal: [pondering, open, calm]
      - when: {Salutation: greeting, UserName: [filled, known]}
        verbal: [Salutation(Name), Acknowledgement(Name)]
        nonverbal: [greet, calm]
      - when: {Salutation: withName, PlayGame: unknown}
        verbal: [Request(PlayGame), Apology(PlayGame), Provide(Name), Express(Play)]
        nonverbal: [open, calm]
      - when: {PlayGame: yes, Confirmed: null, ConfScore: *low_confidence}
        verbal: [Confirm(PlayGame)]
        nonverbal: [pondering, calm]
      - when: {PlayGame: no, GameOver: no}
        verbal: [Accept(NoPlay), Acknowledgement(PlayGame)]
        nonverbal: [negative, calm]
      - when: {PlayGame: yes, Instructions: unprovided}
        verbal: [Provide(Play), Accept(Play)]
        nonverbal: [open, postures, calm]
      - when: {PlayGame: yes, Instructions: provided, Asker: unknown}
        verbal: [Request(Asker)]
        nonverbal: [open, pondering, calm]
      - when: {PlayGame: yes, Asker: [robot, user], Confirmed: null, ConfScore: *low_confidence}
        verbal: [Confirm(Asker)]
        nonverbal: [pondering, calm]
      - when: {PlayGame: yes, Asker: [robot, user]}
        verbal: [Accept(Asker), Acknowledgement(Asker)]
        nonverbal: [positive, calm]
      - when: {PlayGame: ready, Asker: robot, QuizGame: unplayed}
        children: [robot_asks]
      - when: {PlayGame: ready, Asker: user, QuizGame: unplayed}
        children: [user_asks]
      - when: {PlayGame: ready, Asker: robot, QuizGame: keepPlaying, Salutation: regreeting}
        children: [robot_asks]
      - when: {PlayGame: ready, Asker: user, QuizGame: keepPlaying, Salutation: regreeting}
        children: [user_asks]
      - when: {QuizGame: semiplayed}
        verbal: [Request(KeepPlaying), Express(KeepPlaying)]
        nonverbal: [positive, calm]
      - when: {QuizGame: keepPlaying, Salutation: withName}
        verbal: [Salutation(ContinuePlaying), Confirm(KeepPlaying), Accept(KeepPlaying), Acknowledgement(KeepPlaying)]
        nonverbal: [positive, calm]
      - when: {QuizGame: keepPlaying, Salutation: regreeting}
        verbal: [SwitchRole(Asker), SwitchRole(Question), SwitchRole(Answer)]
        nonverbal: [open, calm]
      - when: {QuizGame: stopPlaying, Confirmed: {not: yes}}
        verbal: [Confirm(StopPlaying)]
        nonverbal: [pondering, calm]
      - when: {QuizGame: stopPlaying, GameFun: unknown, GameOver: no}
        verbal: [Accept(StopPlaying), Acknowledgement(StopPlaying), Stop(PlayGame)]
        nonverbal: [calm, negative]
      - when: {QuizGame: [played, stopPlaying], GlobalGameScore: unprovided}
        verbal: [Provide(GlobalGameScore), Express(GlobalGameScore)]
        nonverbal: [NodYes, NodNo, calm]
      - when: {QuizGame: [played, stopPlaying], GameFun: unknown, GameOver: no}
        verbal: [Request(GameFun)]
        nonverbal: [open, pondering, calm]
      - when: {GameFun: yes, GameOver: no}
        verbal: [Accept(Fun), Express(Fun)]
        nonverbal: [positive, calm]
      - when: {GameFun: no, GameOver: no}
        verbal: [Accept(NoFun), Express(NoFun), Apology(GameFun)]
        nonverbal: [negative, calm]
      - when: {GameOver: yes}
        verbal: [Salutation(Closing)]
        nonverbal: [farewell, calm]

  robot_asks:
    id: [1, 0]
    description: the robot quizzes the user - game instructions, question loop, game score
    variables: &game_view [QuizGame, GameInstructions, QuestionState, MaxQuestions, GameScore, ExpressedScore]
    verbal: [Provide(GameInstructions), Provide(StartGame), Retrieve(Question), Provide(GamePerformance),
             Feedback(GamePerformance), Express(Success), Express(Failure), Feedback(Success), Feedback(Failure),
             Express(GamePerformance), Stop(Question), Request(StopPlaying), Acknowledgement(GameInstructions)]
    nonverbal: [open, positive, negative, pondering, postures, calm]
    children: [ask_question]
    terminal: &game_over {QuizGame: [semiplayed, played]}
    constraints:
      - &instructions
        when: {QuizGame: *before_round, GameInstructions: unprovided}
        verbal: [Provide(GameInstructions)]
        nonverbal: [open, postures, calm]
      - &start
        when: {QuizGame: *before_round}
        verbal: [Provide(StartGame), Acknowledgement(GameInstructions)]
        nonverbal: [positive, calm]
      - when: {QuizGame: playing, QuestionState: unasked, MaxQuestions: no}
        children: [ask_question]
      - when: {QuizGame: playing, QuestionState: confirmed, MaxQuestions: no}
        verbal: [Retrieve(Question), Request(StopPlaying)]
        nonverbal: [pondering, open, calm]
      - &performance
        when: {QuizGame: playing, MaxQuestions: yes, GameScore: unknown}
        verbal: [Provide(GamePerformance), Feedback(GamePerformance)]
        nonverbal: [open, pondering, calm]
      - &good
        when: {QuizGame: playing, GameScore: good, ExpressedScore: no}
        verbal: [Express(Success), Feedback(Success), Express(GamePerformance)]
        nonverbal: [positive, calm]
      - &bad
        when: {QuizGame: playing, GameScore: bad, ExpressedScore: no}
        verbal: [Express(Failure), Feedback(Failure), Express(GamePerformance)]
        nonverbal: [negative, pondering, calm]
      - &round_end
        when: {QuizGame: playing, ExpressedScore: yes}
        verbal: [Stop(Question)]
        nonverbal: [open, calm]

  user_asks:
    id: [1, 1]
    description: the user quizzes the robot
    variables: *game_view
    verbal: [Provide(GameInstructions), Provide(StartGame), Request(ContinuePlaying), Provide(GamePerformance),
             Feedback(GamePerformance), Express(Success), Express(Failure), Feedback(Success), Apology(Failure),
             Express(GamePerformance), Stop(Question), Request(StopPlaying), Acknowledgement(GameInstructions)]
    nonverbal: [open, positive, negative, pondering, postures, calm]
    children: [answer_question]
    terminal: *game_over
    constraints:
      - *instructions
      - *start
      - when: {QuizGame: playing, QuestionState: unasked, MaxQuestions: no}
        children: [answer_question]
      - when: {QuizGame: playing, QuestionState: confirmed, MaxQuestions: no}
        verbal: [Request(ContinuePlaying), Request(StopPlaying)]
        nonverbal: [open, pondering, calm]
      - *performance
      - when: {QuizGame: playing, GameScore: good, ExpressedScore: no}
        verbal: [Express(Success), Feedback(Success), Express(GamePerformance)]
        nonverbal: [positive, calm]
      - when: {QuizGame: playing, GameScore: bad, ExpressedScore: no}
        verbal: [Express(Failure), Apology(Failure), Express(GamePerformance)]
        nonverbal: [negative, pondering, calm]
      - *round_end

  ask_question:
    id: [2, 0]
    description: the robot asks one question - with or without answers, re-asks, classifies, gives feedback
    variables: &question_view [QuestionState, AnswerState, ConfScore, Confirmed]
    verbal: [Provide(Question), Provide(Answers), Request(Answer), Apology(Answer), Confirm(Answer), Classify(Answer),
             Feedback(CorrectAnswer), Feedback(IncorrectAnswer), Provide(CorrectAnswer), Feedback(Answer),
             Acknowledgement(Answer), Acknowledgement(IncorrectAnswer)]
    nonverbal: [open, positive, negative, pondering, calm]
    terminal: &question_over {QuestionState: confirmed}
    constraints:
      - when: {QuestionState: unasked}
        verbal: [Provide(Question), Provide(Answers)]
        nonverbal: [open, pondering, calm]
      - when: {QuestionState: askedWithoutAnswers, AnswerState: [unanswered, unknown]}
        verbal: [Provide(Answers)]
        nonverbal: [open, pondering, calm]
      - when: {QuestionState: [askedWithAnswers, askedWithoutAnswers, reaskedWithAnswers, reaskedWithoutAnswers], AnswerState: [unanswered, unknown]}
        verbal: [Request(Answer), Apology(Answer)]
        nonverbal: [open, pondering, calm]
      - when: {AnswerState: unclassified, Confirmed: null, ConfScore: *low_confidence}
        verbal: [Confirm(Answer), Feedback(Answer)]
        nonverbal: [pondering, calm]
      - when: {AnswerState: unclassified}
        verbal: [Classify(Answer), Acknowledgement(Answer)]
        nonverbal: [pondering, calm]
      - when: {AnswerState: correct}
        verbal: [Feedback(CorrectAnswer)]
        nonverbal: [positive, calm]
      - when: {AnswerState: incorrect, QuestionState: [askedWithAnswers, askedWithoutAnswers]}
        verbal: [Feedback(IncorrectAnswer), Acknowledgement(IncorrectAnswer)]
        nonverbal: [negative, pondering, calm]
      - when: {AnswerState: [incorrect, unknown], QuestionState: [reaskedWithAnswers, reaskedWithoutAnswers]}
        verbal: [Provide(CorrectAnswer)]
        nonverbal: [negative, open, calm]

  answer_question:
    id: [2, 1]
    description: the user asks one question - take it, retrieve and give an answer, take feedback
    variables: *question_view
    verbal: [Request(Question), Request(Answers), Confirm(Question), Apology(Question), Retrieve(Answer),
             Retrieve(Answers), Provide(Answer), Acknowledgement(CorrectAnswer), Apology(IncorrectAnswer),
             Request(CorrectAnswer), Acknowledgement(Question), Acknowledgement(Answers)]
    nonverbal: [open, positive, negative, pondering, calm]
    terminal: *question_over
    constraints:
      - when: {QuestionState: unasked}
        verbal: [Request(Question)]
        nonverbal: [open, pondering, calm]
      - when: {QuestionState: askedWithoutAnswers, AnswerState: unanswered}
        verbal: [Request(Answers), Retrieve(Answers)]
        nonverbal: [open, pondering, calm]
      - when: {QuestionState: [askedWithAnswers, askedWithoutAnswers, reaskedWithAnswers, reaskedWithoutAnswers], AnswerState: unanswered, Confirmed: null, ConfScore: *low_confidence}
        verbal: [Confirm(Question), Apology(Question)]
        nonverbal: [pondering, calm]
      - when: {QuestionState: [askedWithAnswers, askedWithoutAnswers, reaskedWithAnswers, reaskedWithoutAnswers], AnswerState: unanswered}
        verbal: [Retrieve(Answer), Acknowledgement(Question), Acknowledgement(Answers)]
        nonverbal: [pondering, calm]
      - when: {AnswerState: unclassified}
        verbal: [Provide(Answer)]
        nonverbal: [positive, calm]
      - when: {AnswerState: correct}
        verbal: [Acknowledgement(CorrectAnswer)]
        nonverbal: [positive, calm]
      - when: {AnswerState: incorrect}
        verbal: [Apology(IncorrectAnswer), Request(CorrectAnswer)]
        nonverbal: [negative, pondering, calm]

# Model transitions F: the role switch moves to the sibling game through the root; stopping unwinds to the root.
transitions:
  - name: switch_to_user_asks
    from: [robot_asks]
    when: {Asker: user, QuizGame: interrupted}
    to: user_asks
  - name: switch_to_robot_asks
    from: [user_asks]
    when: {Asker: robot, QuizGame: interrupted}
    to: robot_asks
  - name: stop_playing
    from: [robot_asks, user_asks]
    when: {QuizGame: stopPlaying}
    to: root

# Section 3: +10 for a correct answer or reaching a terminal state ("in which the user will be prompted to play
# again": the end of a game round, the game sub-dialogues' terminal states; see docs/quiz-domain.md), -10 for
# s[t+1] = s[t] or s[t+1] = s[t-1], +1 for imitating the user's gesture.
reward:
  events:
    correct_answer: {value: 10, entering: {AnswerState: correct}}
  terminal: {value: 10, entering: {QuizGame: [semiplayed, played]}}
  repeated_state: -10
  imitation: 1
