# @package _global_
# A2C that solves LunarLanderContinuous (mean return >= 200 over 100 deterministic episodes within
# 5M frames): the values live in tuned/a2c_lunarlander_continuous.yaml, which this pair selects, so
# `algo=a2c env=lunarlander_continuous` trains the same recipe.
defaults:
  - override /algo: a2c
  - override /env: lunarlander_continuous
