"""Neural Kernel Fields: learned data-dependent kernels fitted by kernel ridge regression."""
