"""Generated C of nsctrl (package data). Regenerate with `make derive`; never edit."""
