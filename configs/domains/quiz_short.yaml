# The Quiz shortened for a user study with people (issue 39): one round of one question, where the paper's game
# has two rounds of three; a whole participant of the pilot then takes about 13 minutes (one round of two
# questions took 16, docs/user-study.md). Everything else is configs/domains/quiz.yaml's; the counters are
# hidden, so every subtask sees the states it sees in the Quiz, and only the steps left before a round ends, and
# before the game ends, are fewer (docs/domain-format.md: lengths, length).
extends: quiz.yaml
domain: quiz_short
description: The Quiz of Table 2, one round of one question (a user study's length).
length: {rounds: 1, questions: 1}
