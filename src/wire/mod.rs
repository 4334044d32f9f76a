//! The JSON forms of a problem and a solution, shared by the HTTP API and the CLI.
//!
//! These types mirror `openapi.yaml`:
//!
//! - `problem`: the request's form (as `mtsp gen` writes it) and `Id`, an agent's or task's
//!   name as the caller wrote it (text or an integer);
//! - `decode`: the one reader of a request, `decode(body, caps)`, with every rule of the
//!   contract and every fault reported at its JSON pointer;
//! - `solution`: the solution, progress and plan forms a client reads back.

pub mod decode;
pub mod problem;
pub mod solution;

pub use decode::{decode, decode_in, Caps, DecodeError, Decoded};
pub use decode::{MAX_COORDINATE, MAX_ERRORS, MAX_ITERATIONS, MAX_NEIGHBORS, MAX_TIME_LIMIT_S};
pub use problem::{
    route_ends, AgentDto, AlgorithmDto, DistanceDto, Id, ModeDto, OptionsDto, ProblemDto, TaskDto,
};
pub use solution::{ChangesDto, CostsDto, PlanDto, ProgressDto, RouteDto, SolutionDto};
pub use solution::{ReassignedDto, ViolationDto};
