//! Control design and the cloud-side circuits: chains, gains, observer, feedback, integrators.
