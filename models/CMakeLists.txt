# mvrl::models (policy networks, VAEs, the multi-view model) arrives with the PPO issue.
