format: jb-book
root: intro
parts:
  - caption: Foundations
    chapters:
      - file: notation
      - file: mdps
      - file: value_iteration
      - file: policy_iteration
  - caption: Learning from experience
    chapters:
      - file: td_prediction
      - file: td_control
      - file: double_q
  - caption: Exploration
    chapters:
      - file: bandits
  - caption: Continuous states
    chapters:
      - file: continuous_state
      - file: fitted_value_iteration
      - file: linear_fa
  - caption: Deep reinforcement learning
    chapters:
      - file: dqn
      - file: policy_gradients
      - file: trust_regions
      - file: pg_agents
      - file: continuous_control
  - caption: Planning by search
    chapters:
      - file: mcts
  - caption: For instructors
    chapters:
      - file: grading
  - caption: Appendix
    chapters:
      - file: theorems
      - file: contracts
      - file: published
      - file: performance
