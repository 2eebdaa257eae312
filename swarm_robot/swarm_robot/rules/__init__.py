"""The local rules, one module per mechanism of the controller."""
