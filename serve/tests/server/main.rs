//! The explorer's server tests, in one test binary (each binary links the
//! whole stack, about a minute on 2 cores): every endpoint and the hostile
//! requests in process (`api`), and the load test over loopback (`load`).

mod api;
mod load;
