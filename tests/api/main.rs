mod boundary;
mod errors;
mod helpers;
mod lifecycle;
mod openapi;
mod pictures;
mod router;
mod shutdown;
