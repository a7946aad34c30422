"""The calibration problem (what SALib calls the problem): parameters, targets, the objective, the model protocol."""
