"""The recurrent network of ARNNEDVSC (16)-(21) and its compiled kernel."""
