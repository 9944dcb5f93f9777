"""Teaching from a demonstration (the seed's §4.2): recorded motion x and force f, from the
project's recordings, their CSV export or ROS 2 bags, segmented by contact into P1–P3 and fitted
(DMP weights and λ for motion, Ω, x_zf or f_d for force) into a skill file."""
