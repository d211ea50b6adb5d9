"""What a run shows: the tape, the metrics of the paper, figures and reports."""
