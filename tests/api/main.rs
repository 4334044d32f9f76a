mod boundary;
mod errors;
mod helpers;
mod lifecycle;
mod openapi;
mod router;
mod shutdown;
