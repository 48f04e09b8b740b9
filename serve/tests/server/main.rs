//! The explorer's server tests, in one test binary (each binary links the
//! whole stack, about a minute on 2 cores): every endpoint and the hostile
//! requests in process (`api`), the hostile connections and who may drive
//! the server, over loopback (`hostile`), and the load test (`load`).

mod api;
mod hostile;
mod load;
