"""What a person reads: display units, the JSON convention, the presenter of a study run."""
