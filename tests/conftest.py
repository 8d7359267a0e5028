import torch

# The batched ops in these tests are tiny; extra intra-op threads only contend on 2 cores.
torch.set_num_threads(1)
