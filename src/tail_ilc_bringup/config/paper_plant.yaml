# The plant of the paper's study preset (`make demo PRESET=paper`): mmpa_model's
# config/mmpa.yaml with the position dependence the paper's setting has, a commutation
# ripple aligned with x and y (force gains 1 + eps cos(2 pi x / pitch), y twin), and no
# 45-degree array, couplings or levitation leak; a stroke that holds the class's moves
# from 0 to +0.3 m. One term of zero amplitude stands for none (a ROS parameter list
# cannot be empty).
"/**":
  ros__parameters:
    commutation_eps: 0.005
    wrench_error_terms: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    stroke: [-0.5, 0.5, -0.5, 0.5]
