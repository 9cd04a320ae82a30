"""The expert dataset, below both the expert that writes it (ilc_expert) and the students
that train from it (tail_ilc_ff): its format on disk and its writer (``dataset.py``), the
same dataset as a bag of ExpertRecord messages (``bag.py``), and either read
(``loader.py``)."""
