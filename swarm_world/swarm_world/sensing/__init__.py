"""What robots sense of each other: radio, line of sight, messages."""
