"""The flight report of any bag: its series loaded once, the plots, the one-file HTML page."""
