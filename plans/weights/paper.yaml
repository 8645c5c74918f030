# The weight table that reproduces the paper's Tables I-III (section II.B; values from
# the README's tables, checked against every table by tests/foon/test_paper_experiment.py).
# W_SR: success rate, W_e: efficiency; W_FU = W_SR x W_e (eq. 1).
description: paper (Chen et al.), section II.B, fitted to Tables I-III
defaults:
  pick_place_to_empty:       {success_rate: 0.95, efficiency: 0.95}
  pick_place_onto_stack:     {success_rate: 0.90, efficiency: 0.95}
  move_part_to_empty:        {success_rate: 0.95, efficiency: 0.95}
  move_part_onto_stack:      {success_rate: 0.90, efficiency: 0.95}   # not in the paper
  move_component_to_empty:   {success_rate: 0.90, efficiency: 0.85}
  move_component_onto_stack: {success_rate: 0.80, efficiency: 0.75}
  move_top_to_empty:         {success_rate: 0.95, efficiency: 0.85}
  move_top_onto_stack:       {success_rate: 0.90, efficiency: 0.85}   # not in the paper
  switch:                    {success_rate: 0.80, efficiency: 0.10}   # dual-arm
overrides:
  # The paper assigns W_e per manipulation in 0.90-0.95 without listing them; these three
  # (picking O3 to G1, G5 or G8, onto an empty cell or a stack alike) fit every table.
  - {match: {action: pick_place, part: O3, to: G1}, efficiency: 0.90}
  - {match: {action: pick_place, part: O3, to: G5}, efficiency: 0.90}
  - {match: {action: pick_place, part: O3, to: G8}, efficiency: 0.90}
