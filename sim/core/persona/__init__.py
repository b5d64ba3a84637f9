"""The persona robot of MASK (section 4.3.5) in the simulator: an upper-body humanoid (the
GR1's waist, head and arms) with a face screen, its action library of 13 motions x 7
waist yaws, and kinematic people standing in front of it. HTTP-free."""
