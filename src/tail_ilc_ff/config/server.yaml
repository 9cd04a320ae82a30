# Defaults of `ros2 run tail_ilc_ff server` (override with --ros-args -p name:=value).
"/**":  # every node name: a renamed node (__node:=...) reads this file too
  ros__parameters:
    model: ""                  # model directory (from `ros2 run tail_ilc_ff train`); "" = none yet
    default_policy: ""         # policy when a request leaves it empty; "" = per axis, the whole feedforward training measured best
    max_novelty: 1000.0        # refuse a reference this many times beyond the trained sizes (a 0.8 m move: ~2; acceleration 1e300: 1e299)
    publish_feedforward: true  # publish every served signal on ~/feedforward
    record: true               # record every answered request (~/served) into a bag
    record_dir: ""             # that bag; "" = $TAIL_ILC_BAGS (default bags/) + <UTC time>_tail_ilc_ff
    record_signals: false      # also record every served signal (167 KB each; large under load)
    compute_threads: 1         # BLAS/torch threads; 1 leaves the other cores to the rest of the graph (0 = library default)
