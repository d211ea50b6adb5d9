"""ddarm_sim's side of the graph's contract: what its nodes declare (ddarm_control/graph
holds the rest of the contract: topics, conversions, parameters, statuses)."""
