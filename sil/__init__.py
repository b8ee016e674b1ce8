"""magdrag software-in-the-loop harness (see docs/)."""
