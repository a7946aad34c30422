"""What a person gives on the command line or in small files: rig inputs with parameter sets, quantity options, effects."""
