"""The physics: friction laws, the thesis's reference models, solvers and linear stability."""
