"""The top floor: the study (`demo`: datasets, training, evaluation, its report and
tracking tables), the lab day, the presets and the launch file of the whole graph."""
