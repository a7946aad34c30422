"""What every layer shares: the one family of user-input errors and unit parsing at the boundary."""
