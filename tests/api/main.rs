mod boundary;
mod errors;
mod helpers;
mod lifecycle;
mod obstacles;
mod openapi;
mod router;
mod shutdown;
