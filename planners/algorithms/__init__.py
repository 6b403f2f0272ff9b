"""The planners: search (expansion, cost-to-go), the paper's greedy planner, metrics, OMPL peers."""
