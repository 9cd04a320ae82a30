# Settings of `ros2 run tail_ilc_ff train` (each can be set on the command line: --set
# NAME=VALUE). Generated from the declarations in tail_ilc_ff/training.py by `make
# config`: edit them there, not this file.
# Table I of the paper: TAIL-ILC n_l -> 3 x 800 -> n_l, NN-ILC 4 -> 3 x 6 -> 1, Adam,
# lr 1e-3, 5000 epochs, minibatch 128. NN-ILC trains on every sample of every training
# trajectory (618 x 20833 = 12.9 million samples): minibatches of 128 would make an epoch
# 100 000 steps, so it uses minibatches of 16384 and 60 epochs (about the same number of
# gradient steps as TAIL-ILC's 5000 epochs x 5 minibatches, on 128x as many samples).
# --- DPCA and TAIL-ILC ---
# reconstruction_tolerance: n_l: smallest with mean ||f - T_D T_E f|| <= this x mean
#   ||f||; in (0, 1)
reconstruction_tolerance: 0.002
# n_l: fixed latent size for both bases; 0 = choose from the tolerance; an integer >= 0
n_l: 0
# max_n_l: the largest latent size tried; an integer > 0
max_n_l: 618
# tail_hidden: tail_ilc: hidden layers; one or more layer widths > 0
tail_hidden: [800, 800, 800]
# tail_epochs: tail_ilc: epochs; an integer > 0
tail_epochs: 5000
# tail_batch: tail_ilc: minibatch; an integer > 0
tail_batch: 128
# learning_rate: Adam's learning rate of every net; > 0
learning_rate: 0.001
# --- NN-ILC ---
# nn_hidden: nn_ilc: hidden layers; one or more layer widths > 0
nn_hidden: [6, 6, 6]
# nn_epochs: nn_ilc: epochs; an integer > 0
nn_epochs: 60
# nn_batch: nn_ilc: minibatch; an integer > 0
nn_batch: 16384
# --- the closed-form students ---
# ridge_alphas: tail_ilc_lin: ridges tried, chosen on held-out trajectories; one or more
#   values > 0
ridge_alphas: [1.0e-06, 0.0001, 0.01, 1.0]
# lti_taps: lti_ilc: impulse response kept for lags |m| <= this [samples]; an integer > 0
lti_taps: 4096
# lti_ridge: lti_ilc: ridge, relative to the largest bin power; >= 0
lti_ridge: 1.0e-09
# basis_pitch_range_m: basis_ff: candidate pitches of the position dependence [m]; [min,
#   max] with 0 < min < max
basis_pitch_range_m: [0.004, 0.2]
# basis_max_harmonic: basis_ff: wavevectors max(|n_x|, |n_y|) <= this tried on held-out
#   data; an integer > 0
basis_max_harmonic: 5
# basis_candidates: basis_ff: periodogram peaks per direction tried on held-out data; an
#   integer > 0
basis_candidates: 2
# basis_min_gain: basis_ff: keep the fewest wavevectors within this share of the best
#   held-out error; in [0, 1)
basis_min_gain: 0.0005
# --- the planar nets ---
# planar_hidden: nn_planar: hidden layers; one or more layer widths > 0
planar_hidden: [32, 32, 32]
# planar_stride: nn_planar: every n-th sample of every task is a training sample; an
#   integer > 0
planar_stride: 4
# planar_epochs: nn_planar: epochs; an integer > 0
planar_epochs: 20
# planar_batch: nn_planar: minibatch; an integer > 0
planar_batch: 4096
# seq_channels: seq_ilc: channels of the temporal convolutional network; an integer > 0
seq_channels: 16
# seq_kernel: seq_ilc: kernel of its dilated convolutions (dilations 1, 2, 4, ...); an
#   integer > 0
seq_kernel: 5
# seq_levels: seq_ilc: residual blocks; an integer > 0
seq_levels: 6
# seq_decimation: seq_ilc: it runs at decimation x Ts (f is band-limited by Q); an integer
#   > 0
seq_decimation: 4
# seq_window: seq_ilc: training windows [decimated samples]; an integer > 0
seq_window: 1024
# seq_epochs: seq_ilc: epochs; an integer > 0
seq_epochs: 20
# seq_batch: seq_ilc: minibatch; an integer > 0
seq_batch: 16
# --- novelty, validation, metrics ---
# novelty_margin: novelty 1 = this x the training class's top speed per direction, largest
#   size; > 0
novelty_margin: 1.25
# novelty_place_margin: novelty 1 = this share of the training positions' box beyond it;
#   >= 0
novelty_place_margin: 0.25
# validation_fraction: of the training tasks, held out: every choice (the default policy
#   too) is made on them; in [0, 1)
validation_fraction: 0.1
# eval_trajectories: e_train, e_test, peak tracking: averaged over this many; an integer >
#   0
eval_trajectories: 10
# tracking_seed: which trajectories the metrics draw (seed + 1..4 per metric); an integer
#   >= 0
tracking_seed: 0
# seed: split, net initialization, minibatches; an integer >= 0
seed: 0
