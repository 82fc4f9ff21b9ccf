# The Quiz shortened for a user study with people (issue 39): one round of two questions, where the paper's game
# has two rounds of three. Everything else is configs/domains/quiz.yaml's; the counters are hidden, so every
# subtask sees the states it sees in the Quiz, and only the steps left before a round ends, and before the game
# ends, are fewer (docs/domain-format.md: lengths, length; docs/user-study.md: how long a participant takes).
extends: quiz.yaml
domain: quiz_short
description: The Quiz of Table 2, one round of two questions (a user study's length).
length: {rounds: 1, questions: 2}
