"""The plant FMU: model (1) of the wheeled mobile robot."""
