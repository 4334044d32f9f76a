openapi: 3.1.0
info:
  title: mtsp
  version: 0.1.0
  summary: Min-max multi-depot multiple TSP solver as a service.
  description: |
    Submit a problem (agents at depots, tasks at locations), follow the solve live over
    server-sent events, fetch the solution. Every route below is served by `mtsp serve`.

    Every error is RFC 9457 problem JSON (`application/problem+json`) with `type`, `title`,
    `status`, `detail`, and `errors: [{pointer, message}]` when fields of the body are at
    fault. A refused problem lists every fault found (at most 100), each at its RFC 6901 JSON
    pointer into the body (`""` is the whole body, `/tasks/3/colour` an unknown field); the
    message says what was expected and what was found. `mtsp solve FILE` reads a JSON problem
    with the same rules and reports the same pointers and messages.

    A server started with `--api-keys-file` asks every `/v1` operation for
    `Authorization: Bearer KEY` (the `bearerKey` scheme) and answers 401 without a key it
    knows; `/healthz`, `/readyz`, `/metrics`, `/openapi.yaml`, `/` and `/favicon.svg` stay
    open. Without keys the service is open, as the empty security requirement says.

    A body that this document's JSON Schema accepts can still be refused with 422, for rules
    that relate one value to others, which JSON Schema cannot express:

    - ids are unique among the agents, and among the tasks (`/agents/3/id`; `1` and `"1"` are
      the same id);
    - a `matrix` has one row per node (agents, then tasks) and each row as many entries;
    - `geographic` coordinates are a longitude in [-180, 180] and a latitude in [-90, 90]
      (the schema bounds coordinates only by ±10¹²);
    - an obstacle polygon is simple (no two edges cross) and has an area (not all its
      vertices on one line), and no depot or task lies inside an obstacle;
    - an obstacle `resolution` small enough that its grid over the problem's extent would
      exceed the server's grid or table limit (`--max-table-bytes`);
    - more agents or tasks than the server's `--max-agents` or `--max-tasks`;
    - re-planning fields (issue 14): a route id that is no task's (`/agents/0/route/2`), a task
      twice in one route or in two routes (at the later place), `locked` longer than its route
      or on an unavailable agent (`/agents/1/locked`), a pin (`tasks[].agent`) to an unknown
      or unavailable agent or against another agent's lock (`/tasks/6/agent`). In
      `options.mode: "evaluate"` a task repeated or in two routes is not refused: it is
      reported among the answer's `violations`.
  license:
    name: MIT
    identifier: MIT
servers:
  - url: http://127.0.0.1:8080
tags:
  - name: jobs
  - name: solve
  - name: operations
  - name: pictures
paths:
  /v1/jobs:
    post:
      tags: [jobs]
      operationId: createJob
      summary: Submit a problem as a job.
      description: |
        The job is written to the store (SQLite, or PostgreSQL shared by replicas) before the
        202, so an accepted job survives a crash or a restart, and any replica answers for it.
        It is solved with its options' time limit (or the server's default), capped by the
        server's maximum. Beyond the queue's capacity (counted across replicas), or beyond
        `MTSP_KEY_MAX_ACTIVE` queued and running jobs of one API key, the answer is 429 with
        `Retry-After`.

        With `options.mode: "evaluate"` the job solves nothing: its run measures the plan the
        body's `agents[].route` give and succeeds at once, its solution being the evaluation
        (with `violations`), as `POST /v1/solve` would answer it.

        With an `Idempotency-Key`, a retry is safe: the same key with the same body answers
        200 with the job the first submission made (same id, same `Location`) for as long as
        that job is kept (`MTSP_JOB_TTL_S` after it finishes); the same key with another body
        is a 422. Keys are per API key.
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: >-
            A client's unique key for this submission: a string of up to 255 printable ASCII
            characters, bare or as an RFC 8941 string (`"…"`).
          schema:
            type: string
            minLength: 1
            maxLength: 255
            pattern: '^[\x21-\x7E]([\x20-\x7E]*[\x21-\x7E])?$'
          example: '"order-4711-plan-1"'
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ProblemRequest'
            examples:
              small:
                $ref: '#/components/examples/SmallProblem'
              fleet:
                $ref: '#/components/examples/FleetProblem'
              matrix:
                $ref: '#/components/examples/MatrixProblem'
              geographic:
                $ref: '#/components/examples/GeographicProblem'
              obstacles:
                $ref: '#/components/examples/ObstacleProblem'
              integerIds:
                $ref: '#/components/examples/IntegerIdProblem'
              warmStart:
                $ref: '#/components/examples/WarmStartProblem'
              evaluate:
                $ref: '#/components/examples/EvaluateProblem'
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: >-
            A retry: the `Idempotency-Key` and the body of an earlier submission; its job, as
            it is now.
          headers:
            Location:
              description: The job's URL, `/v1/jobs/{id}`.
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                queuedJob:
                  $ref: '#/components/examples/QueuedJob'
        '202':
          description: Accepted; the job is stored and queued.
          headers:
            Location:
              description: The job's URL, `/v1/jobs/{id}`.
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                queuedJob:
                  $ref: '#/components/examples/QueuedJob'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '413':
          $ref: '#/components/responses/TooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: >-
            The body is JSON but not a valid problem (`errors` names each field at fault), or
            the `Idempotency-Key` was sent before with another body.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              examples:
                invalid:
                  value:
                    type: urn:mtsp:problem:invalid-problem
                    title: Unprocessable Entity
                    status: 422
                    detail: 'the body is JSON but not a valid problem: 1 error'
                    errors:
                      - pointer: /tasks/17/location
                        message: expected [x, y]
                keyReused:
                  value:
                    type: urn:mtsp:problem:idempotency-key-reused
                    title: Unprocessable Entity
                    status: 422
                    detail: 'the Idempotency-Key header "order-4711-plan-1" was sent before with another body; use a new key for a new job'
        '429':
          description: >-
            The queue is full (across replicas), or this API key has `MTSP_KEY_MAX_ACTIVE`
            queued and running jobs; retry after `Retry-After` seconds.
          headers:
            Retry-After:
              schema:
                type: integer
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              examples:
                queueFull:
                  value:
                    type: urn:mtsp:problem:queue-full
                    title: Too Many Requests
                    status: 429
                    detail: the job queue is full; retry in 33 s
                keyBusy:
                  value:
                    type: urn:mtsp:problem:too-many-active-jobs
                    title: Too Many Requests
                    status: 429
                    detail: this API key has as many active jobs as it may have; retry when one finishes
        '503':
          $ref: '#/components/responses/Unavailable'
        default:
          $ref: '#/components/responses/Error'
    get:
      tags: [jobs]
      operationId: listJobs
      summary: The jobs, newest first, a page at a time.
      parameters:
        - name: limit
          in: query
          description: Jobs per page.
          schema:
            type: integer
            minimum: 1
            maximum: 100
            default: 20
        - name: cursor
          in: query
          description: The `next_cursor` of the previous page; absent (or empty) for the first page.
          schema:
            type: string
            pattern: '^[0-9]{0,19}$'
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: One page of jobs.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobList'
              examples:
                page:
                  $ref: '#/components/examples/JobPage'
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: getJob
      summary: A job's status and latest progress.
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: The job.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                succeededJob:
                  $ref: '#/components/examples/SucceededJob'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        default:
          $ref: '#/components/responses/Error'
    delete:
      tags: [jobs]
      operationId: deleteJob
      summary: Remove a job and its solution.
      description: |
        Cancels the job if it is queued or running (as `POST /v1/jobs/{id}/cancel` does) and
        removes it with its solution at once, without waiting for a running solve to stop.
        From then on every endpoint of the job answers 404 (`GET`, `/events`, `/solution`,
        the pictures, `/cancel`, `DELETE`) and the list no longer shows it; an event stream
        already open gets its `done` event and ends. To stop a job and keep its best-so-far,
        cancel it instead.
      security:
        - bearerKey: []
        - {}
      responses:
        '204':
          description: The job is gone.
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}/cancel:
    parameters:
      - $ref: '#/components/parameters/JobId'
    post:
      tags: [jobs]
      operationId: cancelJob
      summary: Stop a job and keep it.
      description: |
        A queued job never starts (status `cancelled` at once, no solution); a running solve
        stops at its next check (within about 100 ms) and keeps its best solution so far
        (status `cancelled`, `/solution` with `stop_reason: cancelled`); a finished job is
        left as it is. The job stays readable until its time to live runs out.

        The answer waits up to 2 s for a running job to stop: 200 with the job once it is
        final (also when it already was), 202 with the job while it is still stopping (poll
        `GET /v1/jobs/{id}` or follow `/events` for the end).
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: The job, final.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                cancelledJob:
                  $ref: '#/components/examples/CancelledJob'
        '202':
          description: The job, still stopping.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                stoppingJob:
                  $ref: '#/components/examples/StoppingJob'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}/replan:
    parameters:
      - $ref: '#/components/parameters/JobId'
    post:
      tags: [jobs]
      operationId: replanJob
      summary: Re-plan a job after what changed since; a new job, warm-started.
      description: |
        A new job (`parent`: this job's id) whose problem is this job's stored problem with
        the patch applied, warm-started from this job's plan: its solution, or its best plan so
        far while it runs (or after it was stopped). Every field of the patch is optional:

        - `done`, `remove_tasks`: these tasks leave the problem (and every route);
        - `add_tasks`: tasks (as in a problem) appended, free for any agent;
        - `positions`: `{agent id: [x, y]}` sets each agent's `start` (where it is now); not
          for a matrix problem, which names places by row;
        - `unavailable`: these agents take no task (`available: false`);
        - `lock_next: n`: the first n tasks of each available agent's route stay first, in that
          order (its `locked`); a former locked prefix keeps its tasks still to do otherwise;
        - `options`: merged over the job's options (RFC 7386: `null` removes one).

        Each agent's `route` in the new problem is its route in this job's plan without the
        tasks that left. The new problem is validated like any submission; a fault the patch
        caused is named at the patch's pointer (`/positions/uav-2` for a start inside an
        obstacle, `/add_tasks/0/location`), any other at the new problem's. The job is read
        from the store, so any replica answers, also after a restart.

        With an `Idempotency-Key`, a retry is safe: the same key with the same job id and the
        same patch answers 200 with the re-plan the first request made, even if this job's
        plan has moved on since; the same key with another patch or job is a 422.
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: >-
            A client's unique key for this re-plan: a string of up to 255 printable ASCII
            characters, bare or as an RFC 8941 string (`"…"`).
          schema:
            type: string
            minLength: 1
            maxLength: 255
            pattern: '^[\x21-\x7E]([\x20-\x7E]*[\x21-\x7E])?$'
          example: replan-4711-3
      requestBody:
        required: false
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ReplanRequest'
            examples:
              dispatch:
                $ref: '#/components/examples/Replan'
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: >-
            A retry: the `Idempotency-Key`, job and patch of an earlier re-plan; its job, as it
            is now.
          headers:
            Location:
              description: The job's URL, `/v1/jobs/{id}`.
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                replannedJob:
                  $ref: '#/components/examples/ReplannedJob'
        '202':
          description: Accepted; the new job is stored and queued.
          headers:
            Location:
              description: The new job's URL, `/v1/jobs/{id}`.
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
              examples:
                replannedJob:
                  $ref: '#/components/examples/ReplannedJob'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          description: The job has no plan yet (queued, or failed before its first plan).
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              example:
                type: urn:mtsp:problem:no-solution
                title: Conflict
                status: 409
                detail: job 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e is queued and has no plan yet to re-plan from
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: >-
            The patch does not fit the job (`errors` names each entry at fault: an unknown
            task or agent id, a duplicate new task id, a position inside an obstacle), or the
            patched problem is not valid, or (`idempotency-key-reused`) the `Idempotency-Key`
            was sent before with another patch or job.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              example:
                type: urn:mtsp:problem:invalid-problem
                title: Unprocessable Entity
                status: 422
                detail: 'the body is JSON but not a valid problem: 2 errors'
                errors:
                  - pointer: /done/3
                    message: the job's problem has no task "site-99"
                  - pointer: /positions/uav-9
                    message: the job's problem has no agent "uav-9"
        '429':
          description: The queue is full, or this API key has as many active jobs as it may.
          headers:
            Retry-After:
              schema:
                type: integer
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              example:
                type: urn:mtsp:problem:queue-full
                title: Too Many Requests
                status: 429
                detail: the job queue is full; retry in 33 s
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}/events:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: jobEvents
      summary: The job's progress as server-sent events.
      description: |
        `event: progress` events (data: a `Progress`), each with an increasing `id`, then
        one `event: done` (data: the final `Job`), and the stream ends. A new subscriber
        first gets the latest progress; with `Last-Event-ID` it gets the events after that
        id that the job still holds (the last 1024). Keep-alive comments while idle (every 15 s by default).

        Between them, `event: plan` events (data: a `Plan`, the job's current plan: its best
        after construction, after a pass, or at a new best of the improvement phase) without
        an `id`, so `Last-Event-ID` always names a progress event. A plan is built at most about
        twice a second (less often for plans that take long to build), and only the latest is
        kept: every subscriber first gets the latest one there is, before any progress event
        (also on a resumed stream, before the progress it replays), then each newer one, and
        the last before `done` is the solution's.
      parameters:
        - name: Last-Event-ID
          in: header
          required: false
          description: The id of the last event seen.
          schema:
            type: string
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: The event stream.
          content:
            text/event-stream:
              schema:
                description: |
                  Each event: `event` is `progress` (data: a `Progress` as JSON), `plan`
                  (data: a `Plan` as JSON) or `done` (data: the final `Job` as JSON); `id` is
                  the event's decimal number, absent on `plan` events.
                type: object
                required: [event, data]
                properties:
                  event:
                    type: string
                    enum: [progress, plan, done]
                  id:
                    type: string
                    pattern: '^[0-9]+$'
                  data:
                    type: string
                    contentMediaType: application/json
              example: |
                event: progress
                id: 1
                data: {"phase":"construct","pass":0,"max_cost":250.1,"total_cost":712.4,"moves_accepted":0,"elapsed_ms":2,"gap":0.214}

                event: plan
                data: {"max_cost":250.1,"total_cost":712.4,"routes":[{"agent":"uav-1","tasks":["t-2","t-1"],"cost":250.1}, ...]}

                event: done
                id: 2
                data: {"id":"0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e","status":"succeeded", ...}
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}/solution:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [jobs]
      operationId: jobSolution
      summary: The job's solution.
      description: |
        Present once the job succeeded, or was stopped (time limit, cancel) while running:
        then it is the best found, with `stop_reason` saying why the search ended.
        `?format=geojson` gives it as a GeoJSON FeatureCollection instead: one LineString per
        route that has tasks (depot, tasks, depot), one Point per depot and per task, with ids
        and costs as properties; map tools open it directly.
      parameters:
        - name: format
          in: query
          required: false
          schema:
            type: string
            enum: [json, geojson]
            default: json
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: The solution.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Solution'
              examples:
                solution:
                  $ref: '#/components/examples/Solution'
            application/geo+json:
              schema:
                type: object
                required: [type, features]
                properties:
                  type:
                    const: FeatureCollection
                  features:
                    type: array
                    items:
                      type: object
              example:
                type: FeatureCollection
                features:
                  - type: Feature
                    geometry:
                      type: LineString
                      coordinates: [[0, 0], [1, 2], [2, 1], [0, 0]]
                    properties: {kind: route, agent: uav-1, cost: 5.89, tasks: 2, longest: true}
                  - type: Feature
                    geometry: {type: Point, coordinates: [0, 0]}
                    properties: {kind: depot, agent: uav-1}
                  - type: Feature
                    geometry: {type: Point, coordinates: [1, 2]}
                    properties: {kind: task, task: t-1, agent: uav-1}
                properties: {max_cost: 5.89, total_cost: 5.89, stop_reason: converged}
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          description: The job has no solution (queued, running, failed, or cancelled before it started).
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              example:
                type: urn:mtsp:problem:no-solution
                title: Conflict
                status: 409
                detail: job 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e is running and has no solution
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}/solution.svg:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [pictures]
      operationId: jobSolutionSvg
      summary: The job's plan as a picture.
      description: |
        The solution drawn on the plane, as in the paper's figures: depots as triangles, tasks
        as circles, one colour per agent, each route a closed path (`path.route`, with
        `data-agent`), the longest one thick and on top (`path.route.longest`), and a caption
        with `max_cost`, `total_cost` and `stop_reason`. Geographic problems are drawn in an
        equirectangular projection (longitudes scaled by the cosine of the mean latitude).
        Large plans drop the labels and thin the strokes; coordinates are rounded to a tenth
        of a pixel. Like `/solution`, 409 while the job has no solution.
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: An SVG document.
          content:
            image/svg+xml:
              schema:
                type: string
              example: |
                <svg xmlns="http://www.w3.org/2000/svg" width="1000" height="1026" viewBox="0 0 1000 1026">
                <g class="routes" fill="none"><path class="route longest" data-agent="uav-1" stroke="#b81e1e" d="M20,980 L120,780,220,880 z"/></g>
                <g stroke="none"><g class="tasks" data-agent="uav-1" fill="#b81e1e"><circle cx="120" cy="780" r="5"/><circle cx="220" cy="880" r="5"/></g></g>
                <g class="depots"><path class="depot" data-agent="uav-1" fill="#b81e1e" d="M20,971.3 l7.8,13 h-15.6 z"/></g>
                <text class="caption" x="20" y="1016">max_cost 5.89 (thick: uav-1) · total_cost 5.89 · stop_reason converged · 1 agents, 2 tasks</text>
                </svg>
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          description: The job has no solution (queued, running, failed, or cancelled before it started).
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/ProblemDetails'
              example:
                type: urn:mtsp:problem:no-solution
                title: Conflict
                status: 409
                detail: job 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e is running and has no solution
        default:
          $ref: '#/components/responses/Error'
  /v1/jobs/{id}/convergence.svg:
    parameters:
      - $ref: '#/components/parameters/JobId'
    get:
      tags: [pictures]
      operationId: jobConvergenceSvg
      summary: The job's convergence as a picture, so far.
      description: |
        `max_cost` (top panel) and `total_cost` (bottom panel) against the seconds since the
        solve began: one point (`circle.point`, with `data-phase` and `data-pass`) per progress
        report of the job, that is per `progress` event of `/events`, joined by steps, with a
        dashed line where each phase begins. It answers at any status: a queued job's chart is
        empty, a running job's shows the curve so far. A job keeps all its reports up to 1024;
        past that every other one is dropped, so the curve still spans the whole run.
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: An SVG document.
          content:
            image/svg+xml:
              schema:
                type: string
              example: |
                <svg xmlns="http://www.w3.org/2000/svg" width="800" height="520" viewBox="0 0 800 520">
                <g class="panel" data-series="max_cost"><path class="series" d="M90.1,57.4 H412.3 V210.2"/>
                <g class="points"><circle class="point" data-phase="search" data-pass="1" cx="90.1" cy="57.4" r="2.6"/><circle class="point" data-phase="search" data-pass="2" cx="412.3" cy="210.2" r="2.6"/></g></g>
                <g class="panel" data-series="total_cost">...</g>
                </svg>
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        default:
          $ref: '#/components/responses/Error'
  /v1/solve:
    post:
      tags: [solve]
      operationId: solve
      summary: Solve a small problem synchronously.
      description: |
        For problems of at most the server's `sync-max-tasks` tasks (413 beyond: use
        `POST /v1/jobs`). The solve runs on the worker pool with at most half the request
        timeout.

        With `options.mode: "evaluate"` nothing is solved: the plan the `agents[].route` give
        (an agent without one is idle) is measured as given and answered 200 in the solution's
        form (its routes, costs and, with fleet fields, schedules) with `violations`, every rule
        it breaks (an empty list when it breaks none). This is how a dispatcher prices a
        manual edit.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ProblemRequest'
            examples:
              small:
                $ref: '#/components/examples/SmallProblem'
              fleet:
                $ref: '#/components/examples/FleetProblem'
              integerIds:
                $ref: '#/components/examples/IntegerIdProblem'
              warmStart:
                $ref: '#/components/examples/WarmStartProblem'
              evaluate:
                $ref: '#/components/examples/EvaluateProblem'
      security:
        - bearerKey: []
        - {}
      responses:
        '200':
          description: The solution; in evaluate mode, the evaluation of the given plan.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Solution'
              examples:
                solution:
                  $ref: '#/components/examples/Solution'
                warmStarted:
                  $ref: '#/components/examples/WarmStartedSolution'
                evaluation:
                  $ref: '#/components/examples/Evaluation'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '408':
          $ref: '#/components/responses/Timeout'
        '413':
          $ref: '#/components/responses/TooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidProblem'
        '429':
          $ref: '#/components/responses/QueueFull'
        '503':
          $ref: '#/components/responses/Unavailable'
        default:
          $ref: '#/components/responses/Error'
  /healthz:
    get:
      tags: [operations]
      operationId: healthz
      summary: The process is up.
      responses:
        '200':
          description: Up.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
              example:
                status: ok
        default:
          $ref: '#/components/responses/Error'
  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: The process can take requests.
      description: |
        Ready while the server is not shutting down and its worker threads are alive. It
        queues nothing and answers at once, also while every worker is busy and the queue is
        full: saturation is not unreadiness (submissions answer 429 with `Retry-After` for
        that), so a busy instance stays in its load balancer.
      responses:
        '200':
          description: Ready.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
              example:
                status: ready
        '503':
          $ref: '#/components/responses/Unavailable'
        default:
          $ref: '#/components/responses/Error'
  /openapi.yaml:
    get:
      tags: [operations]
      operationId: openapi
      summary: This contract.
      responses:
        '200':
          description: The OpenAPI document.
          content:
            application/yaml:
              schema:
                description: The OpenAPI 3.1 document itself (a YAML mapping).
                type: object
              example: "openapi: 3.1.0\n..."
        default:
          $ref: '#/components/responses/Error'
  /metrics:
    get:
      tags: [operations]
      operationId: metrics
      summary: Prometheus metrics.
      description: |
        `mtsp_jobs_submitted_total`, `mtsp_jobs_finished_total{status}`,
        `mtsp_jobs_rejected_total`, `mtsp_queue_depth`, `mtsp_jobs_running`,
        `mtsp_solve_duration_seconds`, `mtsp_problem_tasks`, `mtsp_problem_agents`,
        `mtsp_http_requests_total{method,route,status}`,
        `mtsp_http_request_duration_seconds{method,route,status}`.
      responses:
        '200':
          description: The Prometheus text exposition format.
          content:
            text/plain:
              schema:
                type: string
              example: "# TYPE mtsp_jobs_submitted_total counter\nmtsp_jobs_submitted_total 3\n"
        default:
          $ref: '#/components/responses/Error'
  /:
    get:
      tags: [pictures]
      operationId: page
      summary: A page to submit problems and watch them solve.
      description: |
        One self-contained HTML page (inline style and script; it fetches nothing from other
        sites): paste, upload or generate a problem, submit it, watch the convergence chart
        and the route map from `/events` (the map follows the `plan` events), cancel, see the
        solution's routes when the job is done, and download the solution
        as JSON or GeoJSON. It uses only the endpoints above. A refused or failed job clears
        what the page showed of the previous one (caption, progress line, links).
      responses:
        '200':
          description: The page.
          content:
            text/html:
              schema:
                type: string
              example: "<!doctype html><html lang=\"en\"><head><title>mtsp</title>..."
        default:
          $ref: '#/components/responses/Error'
  /favicon.svg:
    get:
      tags: [pictures]
      operationId: favicon
      summary: The page's icon.
      responses:
        '200':
          description: A small SVG icon.
          content:
            image/svg+xml:
              schema:
                type: string
              example: "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 32 32\">...</svg>"
        default:
          $ref: '#/components/responses/Error'
components:
  securitySchemes:
    bearerKey:
      type: http
      scheme: bearer
      description: |
        An API key, as `Authorization: Bearer KEY`. Needed on every `/v1` operation when the
        server runs with `--api-keys-file` (`MTSP_API_KEYS_FILE`); without one the service is
        open and every caller is the same anonymous owner, which is why each operation also
        lists the empty requirement `{}`. `mtsp keys new NAME` makes a key and the line for
        the keys file. The key is read from this header only, never from the query.
  parameters:
    JobId:
      name: id
      in: path
      required: true
      description: The job's id (a UUID); an unknown or expired id is 404.
      schema:
        type: string
        format: uuid
  schemas:
    Point:
      type: array
      description: x, y.
      items:
        type: number
        minimum: -1000000000000
        maximum: 1000000000000
      minItems: 2
      maxItems: 2
    Id:
      description: |
        An agent's or task's name: a string, or an integer of 64 bits (signed or not), as
        VROOM users send. Each id is echoed back in the solution, its plans and its GeoJSON
        exactly as given: an integer stays an integer, a string a string. Ids are compared by
        their text, so `7` and `"7"` are the same id: two agents (or two tasks) so named
        collide, and the second is refused (422 at its `/id`).
      oneOf:
        - type: integer
          minimum: -9223372036854775808
          maximum: 18446744073709551615
        - type: string
    OptionalId:
      description: |
        An `Id`, unique among the agents (or among the tasks). Omitted or null, it defaults to
        the element's index in its list as a string (`"0"`, `"1"`, …); when an id given in the
        same list already holds that name, the next number not taken (`[{"id": "1"}, {}]`
        names the second `"2"`). A default id never collides with a given one.
      oneOf:
        - $ref: '#/components/schemas/Id'
        - type: 'null'
    Agent:
      type: object
      additionalProperties: false
      required: [depot]
      description: >-
        Every field after `depot` is a fleet field: optional, and when no agent or task has one
        the problem is solved exactly as without them (route cost = length). With any of them a
        route's cost is its duration: distance / speed + Σ service × service_factor. Only the
        `fast` algorithm takes fleet fields (`paper` answers 422 at `/options/algorithm`);
        obstacle distances take them all (a start or end inside a polygon is a 422). A warm
        start alone (`route`, with `available`, and no other fleet field anywhere) is the
        exception: it keeps today's result form (cost = length, no `schedule`, no
        `unassigned`), and `paper` takes it.
      example: {"id": "uav-1", "depot": [0, 0], "start": [4, 1], "end": "open", "speed": 15,
                "service_factor": 0.5, "max_tasks": 12, "max_distance": 18000,
                "max_duration": 1500, "skills": ["camera"]}
      properties:
        id:
          $ref: '#/components/schemas/OptionalId'
        depot:
          $ref: '#/components/schemas/Point'
        start:
          description: >-
            Where the route starts (default the depot): a point, checked like a depot (in range
            for geographic problems). Matrix problems use `start_index` instead.
          example: [4, 1]
          oneOf:
            - $ref: '#/components/schemas/Point'
            - type: 'null'
        start_index:
          type: [integer, 'null']
          minimum: 0
          description: >-
            Matrix problems: the row of the start. Rows after the tasks' (depots first, then
            tasks, then extra points) exist only to be starts or ends.
          example: 5
        end:
          description: >-
            Where the route ends: a point, "depot" (the default) or "open" (at its last task;
            an idle open agent costs 0). An idle agent whose start and end differ still travels
            from one to the other.
          example: open
          oneOf:
            - $ref: '#/components/schemas/Point'
            - type: string
              enum: [open, depot]
            - type: 'null'
        end_index:
          type: [integer, 'null']
          minimum: 0
          description: 'Matrix problems: the row of the end.'
          example: 6
        speed:
          type: [number, 'null']
          exclusiveMinimum: 0
          default: 1
          description: Distance units per time unit (m/s for geographic problems).
          example: 15
        service_factor:
          type: [number, 'null']
          minimum: 0
          default: 1
          description: Multiplies every task's service time for this agent.
          example: 0.5
        max_tasks:
          type: [integer, 'null']
          minimum: 0
          example: 12
        max_distance:
          type: [number, 'null']
          minimum: 0
          description: The route's length from start to end (a battery's range).
          example: 18000
        max_duration:
          type: [number, 'null']
          minimum: 0
          description: The route's duration, travel plus service.
          example: 1500
        skills:
          type: [array, 'null']
          items:
            type: string
          description: What the agent can do; a task's `skills` must all be among them.
          example: [camera, thermal]
        route:
          type: [array, 'null']
          items:
            $ref: '#/components/schemas/Id'
          description: >-
            Re-planning. The agent's current plan, task ids in visiting order (tasks done are
            simply no longer in `tasks`; tasks in no route are free). A solve starts from these
            routes and never returns a worse plan (more tasks served first, then the makespan,
            then the total); on a problem with no other fleet field a task also stays with its
            agent unless moving it lowers the makespan (a re-plan should not churn for a shorter
            total); the solution then carries `warm_start` and `changes`. In evaluate
            mode they are the whole plan to measure. An id that is no task's is a 422 at its
            pointer (`/agents/0/route/2`); outside evaluate mode so is a task given twice.
          example: [pole-17, pole-18]
        locked:
          type: [integer, 'null']
          minimum: 0
          default: 0
          description: >-
            Re-planning. The first `locked` tasks of `route` stay first, in that order, on
            this agent (already committed). At most the route's length, and 0 on an
            unavailable agent (else 422 at `/agents/0/locked`). Evaluate mode ignores it: it
            binds a search, and none runs.
          example: 1
        available:
          type: [boolean, 'null']
          default: true
          description: >-
            Re-planning. `false`: the agent is out of the operation: it takes no task, its
            route is empty and costs 0, and its unlocked tasks go back to the pool. A solution
            that leaves a task out because of it gives the reason `unavailable`; an evaluated
            plan that gives it tasks has an `unavailable` violation.
          example: false
    Task:
      type: object
      additionalProperties: false
      required: [location]
      example: {"id": "pole-17", "location": [1200, 400], "service": 90, "skills": ["thermal"],
                "agents": ["uav-1", "uav-2"]}
      properties:
        id:
          $ref: '#/components/schemas/OptionalId'
        location:
          $ref: '#/components/schemas/Point'
        service:
          type: [number, 'null']
          minimum: 0
          default: 0
          description: Fleet field. Time spent at the task, scaled by the agent's service_factor.
          example: 90
        skills:
          type: [array, 'null']
          items:
            type: string
          description: >-
            Fleet field. The serving agent must have all of them. A skill no agent has is not an
            error in itself: the task then has no agent (see `options.unassigned`).
          example: [thermal]
        agents:
          type: [array, 'null']
          items:
            $ref: '#/components/schemas/Id'
          description: >-
            Fleet field. The ids of the agents allowed to serve it; an unknown id is a 422 at
            its pointer (`/tasks/2/agents/0`).
          example: [uav-1]
        agent:
          description: >-
            Re-planning, fleet field. Pinned: the id of the one agent that must serve the task,
            anywhere in its route. An unknown or unavailable agent, or one other than the agent
            whose locked prefix holds the task, is a 422 at `/tasks/6/agent`. A task left out
            because of its pin gives the reason `pinned`; an evaluated plan that puts it on
            another agent has a `pinned` violation.
          example: uav-2
          oneOf:
            - $ref: '#/components/schemas/Id'
            - type: 'null'
    Options:
      type: object
      description: Every field may be omitted or null for its default.
      additionalProperties: false
      properties:
        algorithm:
          type: [string, 'null']
          enum: [paper, fast, null]
          default: fast
        neighbors:
          type: [integer, 'null']
          minimum: 1
          maximum: 1000
          default: 5
          description: How many nearest depots each task may migrate to.
        seed:
          type: [integer, 'null']
          minimum: 0
          maximum: 18446744073709551615
          default: 1
        time_limit_s:
          type: [number, 'null']
          exclusiveMinimum: 0
          maximum: 1000000000
          description: >-
            Seconds the caller grants: with `fast`, the improvement phase spends them (or stops
            earlier on a stall) and the best plan so far is returned with stop_reason
            `time_limit`. Without it a job runs the migration passes only, cut off at the server
            default (30 s). Capped by the server maximum (600 s by default).
        max_passes:
          type: [integer, 'null']
          minimum: 0
          maximum: 4294967295
        iterations:
          type: [integer, 'null']
          minimum: 1
          maximum: 1000000000
          description: >-
            An iteration budget for the improvement phase; without a time limit the result is
            deterministic for a given seed and server core count.
        unassigned:
          type: [string, 'null']
          enum: [forbid, allow, null]
          default: forbid
          description: >-
            Fleet problems. `forbid`: a task no agent can serve even alone (skills, allowed
            agents, max_tasks 0, or its start → task → end trip beyond a limit) is a 422 naming
            the task and the first reason. `allow`: the plan serves the most tasks it can, then
            minimises the makespan, then the total, and the solution lists the rest under
            `unassigned`. Either way an agent whose own start → end leg breaks its limits is a
            422.
          example: allow
        mode:
          type: [string, 'null']
          enum: [solve, evaluate, null]
          default: solve
          description: >-
            `solve`: find a plan (starting from `agents[].route` when given). `evaluate`: solve
            nothing, and measure the plan the `agents[].route` give (an agent without one is
            idle): the answer is the solution's form for exactly those routes, with
            `violations` listing every rule the plan breaks. A task repeated or in two routes
            is then a violation, not a 422; an unknown id still is a 422. The other options
            (algorithm, limits, seed) are not used.
          example: evaluate
    Distance:
      oneOf:
        - type: object
          description: Straight-line distances (the default).
          additionalProperties: false
          required: [type]
          properties:
            type:
              const: euclidean
        - type: object
          description: >-
            Coordinates are [longitude, latitude] in degrees (the GeoJSON order), longitude in
            [-180, 180] and latitude in [-90, 90] (else 422 naming the element); distances and
            costs are great-circle metres (haversine, mean Earth radius 6371008.8 m).
          additionalProperties: false
          required: [type]
          properties:
            type:
              const: geographic
        - type: object
          additionalProperties: false
          required: [type, matrix]
          properties:
            type:
              const: matrix
            matrix:
              type: array
              description: Square, depots first then tasks, non-negative entries.
              items:
                type: array
                items:
                  type: number
                  minimum: 0
                  maximum: 1000000000000
        - type: object
          description: |
            Plane coordinates among polygonal obstacles: a distance is the length of the
            shortest path that never enters a polygon's interior. Boundaries are free: a depot,
            task or path may lie on an edge or touch a vertex (a point is on an edge when the
            f64 orientation test says exactly so: axis-parallel edges, vertices). Polygons may
            overlap; each must be simple, with at least 3 vertices in either order.

            Without `resolution` the lengths are exact (the visibility graph of the polygon
            vertices). With `resolution` r they come from any-angle search (Basic Theta*,
            uniform-cost: one search per source reaches every node) over an 8-connected grid of
            spacing r, so they are at least the exact lengths; where a gap is too narrow for the
            grid, the exact length is used. The grid may have at most 4194304 points.

            Answered 422 with a pointer: a depot or task strictly inside a polygon (e.g.
            `/tasks/17/location`); one that free space does not connect to the region holding
            the most depots and tasks (each such node is named); a polygon with fewer than 3
            vertices, crossing edges, no area or a non-finite coordinate
            (`/distance/polygons/3`); a non-positive `resolution`; and, naming `/distance`,
            a problem whose (agents + tasks)² × 8-byte distance table exceeds the server's cap
            (`MTSP_MAX_TABLE_BYTES`, default 128 MiB, which is 4096 nodes).

            Each route of the solution carries its `path`.
          additionalProperties: false
          required: [type, polygons]
          properties:
            type:
              const: obstacles
            polygons:
              type: array
              description: Each polygon its vertices in order, as [x, y].
              items:
                type: array
                minItems: 3
                items:
                  type: array
                  minItems: 2
                  maxItems: 2
                  items:
                    type: number
            resolution:
              type: [number, 'null']
              exclusiveMinimum: 0
              description: The grid spacing; omit it for exact distances.
    ProblemRequest:
      type: object
      description: |
        Rules beyond this schema, answered 422 with a pointer: agent ids unique, task ids
        unique (`7` and `"7"` are the same id), a `matrix` distance square with one row per
        node (agents, then tasks), and for `obstacles` the rules in its description. The
        server's limits, also answered 422: at most `MTSP_MAX_AGENTS` agents (default 10000,
        pointer `/agents`) and `MTSP_MAX_TASKS` tasks (default 1000000, pointer `/tasks`);
        coordinates and distances within ±1e12. Every fault is listed, at most 100; a value
        already at fault is not judged again by a later rule.
      additionalProperties: false
      required: [agents, tasks]
      properties:
        agents:
          type: array
          minItems: 1
          items:
            $ref: '#/components/schemas/Agent'
        tasks:
          type: array
          minItems: 1
          items:
            $ref: '#/components/schemas/Task'
        options:
          anyOf:
            - $ref: '#/components/schemas/Options'
            - type: 'null'
        distance:
          anyOf:
            - $ref: '#/components/schemas/Distance'
            - type: 'null'
    JobStatus:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
    Progress:
      type: object
      required: [phase, pass, max_cost, total_cost, moves_accepted, elapsed_ms]
      properties:
        phase:
          type: string
          enum: [distances, construct, search, improve, polish]
          description: >-
            `distances` (obstacle problems) reports the distance table's build, before any
            solution: `pass` counts the rows built and both costs are 0.
        pass:
          type: integer
          minimum: 0
          description: >-
            Completed passes, counted as the solution's `passes`: the migration passes, then in
            `improve` those plus the improvement epochs, so it never goes back.
        max_cost:
          type: number
        total_cost:
          type: number
        moves_accepted:
          type: integer
          minimum: 0
          description: Moves accepted into the plan so far, counted as the solution's `moves_accepted`.
        elapsed_ms:
          type: integer
          minimum: 0
        gap:
          type: number
          description: >-
            (max_cost − lower_bound) / lower_bound against the best lower bound the solve has
            proved so far (see the solution's `lower_bound`): the makespan of this plan is at
            most this fraction above the optimum. A bound is computed before construction, so
            every report with costs carries one; with a time limit, the stronger penalized bound
            (long routes) is proved beside the search and the gap falls when it arrives. Absent
            in `distances` reports and when the bound is 0.
          example: 0.183
    Job:
      type: object
      required: [id, status, created_at, started_at, finished_at, agents, tasks, attempts, progress, error]
      properties:
        id:
          type: string
          format: uuid
        status:
          $ref: '#/components/schemas/JobStatus'
        created_at:
          type: string
          format: date-time
        started_at:
          type: [string, 'null']
          format: date-time
        finished_at:
          type: [string, 'null']
          format: date-time
        agents:
          type: integer
          minimum: 1
        tasks:
          type: integer
          minimum: 1
        attempts:
          type: integer
          minimum: 0
          description: >-
            How many runs of the job have started. More than 1 after its replica crashed or
            shut down while it ran: it went back to the queue and ran again, starting from the
            best plan the lost run left (the better of the runs' plans is the solution). A job whose runs were lost 3 times
            is `failed`.
          example: 1
        progress:
          anyOf:
            - $ref: '#/components/schemas/Progress'
            - type: 'null'
        error:
          type: [string, 'null']
        parent:
          type: string
          format: uuid
          description: >-
            The job this one re-plans (`POST /v1/jobs/{id}/replan`); absent for a submitted
            job.
    ReplanRequest:
      type: object
      additionalProperties: false
      description: What changed since the job was planned; every field is optional.
      properties:
        done:
          type: array
          description: Ids of tasks done since; they leave the problem.
          items:
            $ref: '#/components/schemas/Id'
        remove_tasks:
          type: array
          description: Ids of tasks cancelled; they leave the problem.
          items:
            $ref: '#/components/schemas/Id'
        add_tasks:
          type: array
          description: New tasks, as in a problem (their ids must be new).
          items:
            type: object
        positions:
          type: object
          description: Agent id → where it is now, `[x, y]` (`[lon, lat]`); its `start`.
          additionalProperties:
            type: array
            items:
              type: number
            minItems: 2
            maxItems: 2
        unavailable:
          type: array
          description: Ids of agents that take no task any more.
          items:
            $ref: '#/components/schemas/Id'
        lock_next:
          type: integer
          minimum: 0
          description: Each available agent keeps its next n tasks first, in order.
        options:
          type: object
          description: Options merged over the job's (RFC 7386; `null` removes one).
    JobList:
      type: object
      required: [jobs, next_cursor]
      properties:
        jobs:
          type: array
          items:
            $ref: '#/components/schemas/Job'
        next_cursor:
          type: [string, 'null']
    Route:
      type: object
      required: [agent, tasks, cost]
      properties:
        agent:
          $ref: '#/components/schemas/Id'
        tasks:
          type: array
          items:
            $ref: '#/components/schemas/Id'
        cost:
          type: number
          description: >-
            The route's length; with fleet fields its duration, travel_time + service_time.
        distance:
          type: number
          description: Fleet problems only. Start → tasks → end (nothing after the last task when open).
          example: 3052.9
        travel_time:
          type: number
          description: Fleet problems only. distance / speed.
          example: 203.5
        service_time:
          type: number
          description: Fleet problems only. Σ service × service_factor.
          example: 45
        schedule:
          type: array
          description: Fleet problems only. Per stop, in visiting order, when the agent arrives and leaves.
          example: [{"task": "pole-18", "arrival": 101.8, "departure": 146.8}]
          items:
            type: object
            required: [task, arrival, departure]
            properties:
              task:
                $ref: '#/components/schemas/Id'
              arrival:
                type: number
              departure:
                type: number
        path:
          type: array
          description: >-
            Obstacle problems only (omitted otherwise): the waypoints of the whole route, from
            the agent's start (its depot unless `start` says otherwise) through every task in
            order to its end (nothing after the last task on an open end), never entering an
            obstacle; its length is the route's distance (`cost` without fleet fields). Empty for
            an agent that does not move.
          items:
            type: array
            minItems: 2
            maxItems: 2
            items:
              type: number
    Plan:
      type: object
      description: |
        A running job's current plan, in the solution's form and ids: one route per agent (an
        idle agent's empty), every task in exactly one, `max_cost` and `total_cost` from the
        route costs.
      required: [max_cost, total_cost, routes]
      properties:
        max_cost:
          type: number
        total_cost:
          type: number
        routes:
          type: array
          items:
            $ref: '#/components/schemas/Route'
    Solution:
      type: object
      required: [max_cost, total_cost, routes, assignment, passes, moves_accepted, elapsed_ms, stop_reason, convergence]
      properties:
        max_cost:
          type: number
          description: The longest route's cost (the makespan, minimised first).
        total_cost:
          type: number
          description: The route costs added up (minimised second, among plans of equal max_cost).
        routes:
          type: array
          description: One route per agent, in agent order; an idle agent's route is empty with cost 0.
          items:
            $ref: '#/components/schemas/Route'
        assignment:
          type: object
          description: >-
            Task id → agent id. A JSON object's keys are strings, so an integer task id is its
            digits here; the agent id is echoed as given.
          additionalProperties:
            $ref: '#/components/schemas/Id'
        passes:
          type: integer
          minimum: 0
          description: >-
            Completed search passes: the passes of single-task migrations (what
            `options.max_passes` limits), plus, when the improvement phase ran (a time limit or
            `options.iterations`), its epochs (256 iterations in each worker between two looks
            at the others). The last progress report's `pass` is the same number.
        moves_accepted:
          type: integer
          minimum: 0
          description: >-
            Moves that reached the returned plan: the task migrations the passes kept, plus the
            improvement phase's ruin-and-recreate steps that gave a new best on the way to this
            plan. Annealing steps later undone or superseded and tour re-optimisation (2-opt,
            Or-opt, 3-opt) are not counted, so 0 means the first plan was kept.
        elapsed_ms:
          type: integer
          minimum: 0
          description: Wall-clock time of the solve.
        stop_reason:
          type: string
          enum: [converged, stalled, lower_bound, time_limit, pass_limit, iterations, cancelled]
          description: >-
            Why the solve ended. `converged`: a full pass moved nothing (no time budget or
            iteration budget was given). `stalled`: the improvement phase found nothing better
            for a long while. `lower_bound`: max_cost equals `lower_bound`, so it is optimal, and
            total_cost then stopped falling. `time_limit`, `pass_limit`: that budget ran out.
            `iterations`: the improvement phase ran all of `options.iterations`. `cancelled`: a
            stop request; the solution is the best found so far.
        lower_bound:
          type: number
          description: >-
            A proved lower bound on the makespan of any plan for this problem, for every
            distance kind. With fleet fields it is in time: the larger of, per servable task, the
            least over the agents that may serve it of (start → task → end) / speed + service ×
            service_factor (on a matrix, the cheapest way in plus out), where the triangle
            inequality holds per agent its start → end time, and when every task is servable
            (the spanning forest of the tasks rooted at the starts + Σ per task the least speed ×
            service over its agents) / Σ speeds. Without fleet fields: the larger of the spanning-forest bound (the least T such that,
            over the agents whose cheapest round trip to a task is at most T, the weight of a
            minimum spanning forest of the tasks rooted at their depots, with each pair's cheaper
            direction on asymmetric matrices, plus each working agent's cheapest way home, shared
            among them, is at most T, and so is, for the same number j of working agents, the
            sum of their cheapest round trips plus the minimum spanning tree of the tasks without
            its j − 1 heaviest edges, shared among them; at least MSF / k) and, where the triangle inequality holds
            (Euclidean, geographic, exact obstacle paths), 2 × the distance from the farthest task
            to its nearest depot, and on the plane and the sphere the same for clusters and for
            balls of tasks (the agents serving one each cross to it and back and share its
            spanning tree). With a budget (`time_limit_s` or `iterations`), on the plane and the
            sphere, where routes hold at least 10 tasks each and, with a time limit, where the
            computation fits in a twentieth of it (about 16 µs a task), also the spanning-forest
            bound with Held and Karp's node penalties, which charge a tree for tasks that do not
            have exactly two edges, as every task in a plan has (a tenth above the plain forest
            bound on a uniform 1000 × 100,000 problem), and the same penalties in the bound of
            the best few clusters and balls of tasks (4% to 9% above their plain bound on
            clustered maps). Absent only when a stop came before the distances existed.
          example: 5.89
        gap:
          type: number
          description: >-
            (max_cost − lower_bound) / lower_bound: a certificate that no plan has a makespan
            below max_cost / (1 + gap). 0 means max_cost is optimal. Absent when there is no
            positive bound (every task on a depot, say).
          example: 0.098
        convergence:
          type: array
          items:
            $ref: '#/components/schemas/Progress'
        unassigned:
          type: array
          description: >-
            Fleet problems only (an empty list when every task is served; absent for a warm
            start alone and in evaluate mode, whose `missing` violations say it): the tasks no
            route serves. A specific code is given only when it is provable, the task being
            infeasible for that agent even alone (one reason per agent then); otherwise a single
            `no_room` reason naming an agent that could serve it alone. The lower bound is
            omitted when a servable task is left out, since it covers every servable task.
          example: [{"task": "t-44", "reasons": [
                      {"code": "max_distance", "agent": "uav-1", "detail": "alone: 36715.1 > 18000"},
                      {"code": "max_duration", "agent": "uav-2", "detail": "alone: 2428.8 > 1500"}]}]
          items:
            type: object
            required: [task, reasons]
            properties:
              task:
                $ref: '#/components/schemas/Id'
              reasons:
                type: array
                items:
                  type: object
                  required: [code, detail]
                  properties:
                    code:
                      type: string
                      enum: [max_distance, max_duration, max_tasks, skills, not_allowed, pinned, unavailable, no_room]
                      description: >-
                        `pinned`: the task is pinned to another agent than this one;
                        `unavailable`: this agent is unavailable.
                    agent:
                      $ref: '#/components/schemas/Id'
                    detail:
                      type: string
        warm_start:
          type: object
          description: >-
            Warm starts only (some agent has a `route`): the starting plan's costs, measured as
            given. The solution is never worse by the same rule: no more tasks unrouted, then a
            makespan no higher, then, at an equal makespan, a total no higher.
          required: [max_cost, total_cost, unrouted]
          example: {"max_cost": 9.6, "total_cost": 16.1, "unrouted": 1}
          properties:
            max_cost:
              type: number
            total_cost:
              type: number
            unrouted:
              type: integer
              minimum: 0
              description: Tasks in no starting route.
        changes:
          type: object
          description: >-
            Warm starts only: how much churn the plan asks of a running operation, against the
            starting routes, in the caller's ids.
          required: [reassigned, inserted, reordered]
          example: {"reassigned": [{"task": "t-3", "from": "uav-1", "to": "uav-2"}],
                    "inserted": ["t-4"], "reordered": []}
          properties:
            reassigned:
              type: array
              description: Tasks that were in one agent's route and are now in another's, in task order.
              items:
                type: object
                required: [task, from, to]
                properties:
                  task:
                    $ref: '#/components/schemas/Id'
                  from:
                    $ref: '#/components/schemas/Id'
                  to:
                    $ref: '#/components/schemas/Id'
            inserted:
              type: array
              description: Tasks that were in no starting route and are now served.
              items:
                $ref: '#/components/schemas/Id'
            reordered:
              type: array
              description: Agents that keep at least two of their tasks but visit them in another order.
              items:
                $ref: '#/components/schemas/Id'
        violations:
          type: array
          description: >-
            Evaluate mode only (`options.mode: "evaluate"`; an empty list for a valid plan):
            every rule the given plan breaks. `missing`: a task in no route (`task`);
            `repeated`: a task in a second place (`task`, and the `agent` of that place);
            `max_tasks`, `max_distance`, `max_duration`: a limit of `agent` exceeded; `skills`,
            `not_allowed`: `agent` may not serve `task`; `pinned`: `task` is on `agent` but
            pinned to another; `unavailable`: the unavailable `agent` has tasks. An evaluation
            has `passes` 0, `stop_reason` `converged`, an empty `convergence` and no
            `lower_bound`.
          example: [{"code": "missing", "task": "t-4", "detail": "task \"t-4\" is in no route"},
                    {"code": "repeated", "task": "t-1", "agent": "uav-2",
                     "detail": "task \"t-1\" is also in the route of agents[0]"}]
          items:
            type: object
            required: [code, detail]
            properties:
              code:
                type: string
                enum: [missing, repeated, max_tasks, max_distance, max_duration, skills, not_allowed, pinned, unavailable]
              task:
                $ref: '#/components/schemas/Id'
              agent:
                $ref: '#/components/schemas/Id'
              detail:
                type: string
    Health:
      type: object
      required: [status]
      properties:
        status:
          type: string
    FieldProblem:
      type: object
      required: [pointer, message]
      properties:
        pointer:
          type: string
          description: >-
            An RFC 6901 JSON pointer into the request body: `""` is the whole body; an unknown
            field's pointer names it (`/options/speeed`); `~` and `/` in a key are `~0` and `~1`.
        message:
          type: string
    ProblemDetails:
      type: object
      description: RFC 9457 problem details.
      required: [type, title, status, detail]
      properties:
        type:
          type: string
        title:
          type: string
        status:
          type: integer
          minimum: 400
          maximum: 599
        detail:
          type: string
        errors:
          type: array
          description: Every field at fault, in the order found; at most 100.
          maxItems: 100
          items:
            $ref: '#/components/schemas/FieldProblem'
  responses:
    Unauthorized:
      description: |
        The server runs with API keys and the request has none (`WWW-Authenticate: Bearer
        realm="mtsp"`), or one it does not know (`..., error="invalid_token"`).
      headers:
        WWW-Authenticate:
          description: The bearer challenge (RFC 6750).
          schema:
            type: string
          example: Bearer realm="mtsp", error="invalid_token"
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:unauthorized
            title: Unauthorized
            status: 401
            detail: the API key is not one this service knows
    Error:
      description: An error.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:method-not-allowed
            title: Method Not Allowed
            status: 405
            detail: method not allowed
    BadRequest:
      description: A query parameter is wrong.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:bad-request
            title: Bad Request
            status: 400
            detail: limit must be between 1 and 100
    MalformedJson:
      description: The body is not JSON.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:malformed-json
            title: Bad Request
            status: 400
            detail: 'malformed JSON: EOF while parsing an object at line 1 column 1'
    InvalidProblem:
      description: The body is JSON but not a valid problem; `errors` names each field at fault.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:invalid-problem
            title: Unprocessable Entity
            status: 422
            detail: 'the body is JSON but not a valid problem: 4 errors'
            errors:
              - pointer: /tasks/17/location
                message: expected an array of two numbers, found 1 element
              - pointer: /tasks/3/colour
                message: unknown field; the fields here are id, location
              - pointer: /options/time_limit_s
                message: must be more than 0 and at most 1000000000 seconds, not 1000000000000
              - pointer: /tasks/5/id
                message: duplicate id "7" (first at tasks[2])
    NotFound:
      description: No such job (or it expired), or no such route.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:not-found
            title: Not Found
            status: 404
            detail: no job "0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e"
    Timeout:
      description: The request took longer than the server's request timeout.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:timeout
            title: Request Timeout
            status: 408
            detail: request timed out
    TooLarge:
      description: The body is over the size limit, or (for `/v1/solve`) the problem is too big to solve synchronously.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:too-large
            title: Payload Too Large
            status: 413
            detail: POST /v1/solve takes at most 2000 tasks; submit larger problems to POST /v1/jobs
    UnsupportedMediaType:
      description: The body is not `application/json`.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:unsupported-media-type
            title: Unsupported Media Type
            status: 415
            detail: the body must be application/json, not "text/plain"
    QueueFull:
      description: The job queue is full; retry later.
      headers:
        Retry-After:
          description: Seconds to wait.
          schema:
            type: integer
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:queue-full
            title: Too Many Requests
            status: 429
            detail: the job queue is full; retry in 1 s
    Unavailable:
      description: The server is shutting down, or not ready.
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/ProblemDetails'
          example:
            type: urn:mtsp:problem:unavailable
            title: Service Unavailable
            status: 503
            detail: the server is shutting down
  examples:
    SmallProblem:
      summary: Two agents, four tasks, Euclidean distances.
      value:
        agents:
          - id: uav-1
            depot: [0.0, 0.0]
          - id: uav-2
            depot: [10.0, 10.0]
        tasks:
          - id: t-1
            location: [1.0, 2.0]
          - id: t-2
            location: [2.0, 1.0]
          - id: t-3
            location: [9.0, 8.0]
          - id: t-4
            location: [8.0, 9.0]
        options:
          algorithm: fast
          neighbors: 2
          seed: 1
          time_limit_s: 5
    FleetProblem:
      summary: >-
        A mixed fleet: two drones at 15 and 10 m/s (the second lands wherever it finishes), a
        slow ground robot that starts away from its depot, ends at its charger and alone has a
        gripper; inspections take time.
      value:
        agents:
          - id: uav-1
            depot: [0, 0]
            speed: 15
          - id: uav-2
            depot: [0, 0]
            speed: 10
            service_factor: 0.5
            end: open
          - id: ugv-1
            depot: [500, 500]
            start: [450, 520]
            end: [0, 0]
            speed: 1.5
            max_distance: 5000
            skills: [gripper]
        tasks:
          - id: pole-17
            location: [1200, 400]
            service: 90
          - id: pole-18
            location: [1300, 800]
            service: 45
          - id: sample-2
            location: [600, 450]
            service: 30
            skills: [gripper]
        options:
          unassigned: allow
          time_limit_s: 2
    MatrixProblem:
      summary: One agent, two tasks, a user distance matrix (depot first).
      value:
        agents:
          - id: van
            depot: [0, 0]
        tasks:
          - id: a
            location: [0, 1]
          - id: b
            location: [1, 0]
        distance:
          type: matrix
          matrix:
            - [0, 1, 1]
            - [1, 0, 2]
            - [1, 2, 0]
    GeographicProblem:
      summary: Two couriers in Paris and London, longitude first; costs come back in metres.
      value:
        agents:
          - id: paris
            depot: [2.3522, 48.8566]
          - id: london
            depot: [-0.1276, 51.5072]
        tasks:
          - id: lille
            location: [3.0573, 50.6292]
          - id: calais
            location: [1.8587, 50.9513]
          - id: reading
            location: [-0.9781, 51.4543]
        options:
          time_limit_s: 2
        distance:
          type: geographic
    IntegerIdProblem:
      summary: Integer ids, as VROOM users send; the solution echoes them as integers.
      value:
        agents:
          - id: 1
            depot: [0.0, 0.0]
          - id: 2
            depot: [10.0, 10.0]
        tasks:
          - id: 101
            location: [1.0, 2.0]
          - id: 102
            location: [9.0, 8.0]
          - id: t-3
            location: [2.0, 9.0]
    WarmStartProblem:
      summary: >-
        A re-plan: the agents' current routes as the start, t-4 new; the answer is never worse
        than the start and says what changed.
      value:
        agents:
          - id: uav-1
            depot: [0.0, 0.0]
            route: [t-1, t-3, t-2]
          - id: uav-2
            depot: [10.0, 10.0]
            route: []
        tasks:
          - id: t-1
            location: [1.0, 2.0]
          - id: t-2
            location: [2.0, 1.0]
          - id: t-3
            location: [9.0, 8.0]
          - id: t-4
            location: [8.0, 9.0]
    EvaluateProblem:
      summary: >-
        Price a manual edit: uav-1's first task is committed, t-3 is pinned to uav-2, and the
        plan is measured as given (t-4 is in no route).
      value:
        agents:
          - id: uav-1
            depot: [0.0, 0.0]
            route: [t-1, t-2, t-3]
            locked: 1
          - id: uav-2
            depot: [10.0, 10.0]
            route: []
        tasks:
          - id: t-1
            location: [1.0, 2.0]
          - id: t-2
            location: [2.0, 1.0]
          - id: t-3
            location: [9.0, 8.0]
            agent: uav-2
          - id: t-4
            location: [8.0, 9.0]
        options:
          mode: evaluate
    ObstacleProblem:
      summary: Two robots in a yard with a wall and a shed; each route comes with its path.
      value:
        agents:
          - id: r1
            depot: [0, 0]
          - id: r2
            depot: [10, 0]
        tasks:
          - id: a
            location: [0, 8]
          - id: b
            location: [10, 8]
          - id: c
            location: [5, 9]
          - id: d
            location: [2, 2]
        options:
          time_limit_s: 1
        distance:
          type: obstacles
          polygons:
            - [[4, -2], [6, -2], [6, 6], [4, 6]]
            - [[1, 3], [3, 3], [2, 5]]
    QueuedJob:
      value:
        id: 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e
        status: queued
        created_at: '2026-12-13T09:00:00Z'
        started_at: null
        finished_at: null
        agents: 2
        tasks: 4
        attempts: 0
        progress: null
        error: null
    Replan:
      summary: Two sites done, one cancelled, one new; a drone moved and one dropped out.
      value:
        done: [site-0, site-1]
        remove_tasks: [site-7]
        add_tasks:
          - id: site-20
            location: [40, 60]
        positions:
          uav-1: [12.5, 30]
        unavailable: [uav-2]
        lock_next: 1
        options:
          time_limit_s: 1
    ReplannedJob:
      value:
        id: 5c1d7a3e-2b4f-4e8a-9c6d-1f2e3a4b5c6d
        status: queued
        created_at: '2026-12-13T09:05:00Z'
        started_at: null
        finished_at: null
        agents: 3
        tasks: 18
        attempts: 0
        progress: null
        error: null
        parent: 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e
    SucceededJob:
      value:
        id: 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e
        status: succeeded
        created_at: '2026-12-13T09:00:00Z'
        started_at: '2026-12-13T09:00:00.001Z'
        finished_at: '2026-12-13T09:00:00.012Z'
        agents: 2
        tasks: 4
        attempts: 1
        progress:
          phase: polish
          pass: 2
          max_cost: 6.47
          total_cost: 12.94
          moves_accepted: 0
          elapsed_ms: 1
          gap: 0.098
        error: null
    CancelledJob:
      value:
        id: 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e
        status: cancelled
        created_at: '2026-12-13T09:00:00Z'
        started_at: '2026-12-13T09:00:00.001Z'
        finished_at: '2026-12-13T09:00:03.100Z'
        agents: 200
        tasks: 20000
        attempts: 1
        progress:
          phase: polish
          pass: 4
          max_cost: 104.2
          total_cost: 11691.3
          moves_accepted: 3503
          elapsed_ms: 3099
        error: null
    StoppingJob:
      value:
        id: 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e
        status: running
        created_at: '2026-12-13T09:00:00Z'
        started_at: '2026-12-13T09:00:00.001Z'
        finished_at: null
        agents: 200
        tasks: 20000
        attempts: 1
        progress:
          phase: construct
          pass: 0
          max_cost: 131.7
          total_cost: 12044.9
          moves_accepted: 0
          elapsed_ms: 2950
        error: null
    JobPage:
      value:
        jobs:
          - id: 0b9e4c9e-7d5a-4a4e-9a53-2f0f1b2c3d4e
            status: succeeded
            created_at: '2026-12-13T09:00:00Z'
            started_at: '2026-12-13T09:00:00.001Z'
            finished_at: '2026-12-13T09:00:00.012Z'
            agents: 2
            tasks: 4
            attempts: 1
            progress: null
            error: null
        next_cursor: null
    Solution:
      value:
        max_cost: 6.47
        total_cost: 12.94
        routes:
          - agent: uav-1
            tasks: [t-1, t-2]
            cost: 6.47
          - agent: uav-2
            tasks: [t-3, t-4]
            cost: 6.47
        assignment:
          t-1: uav-1
          t-2: uav-1
          t-3: uav-2
          t-4: uav-2
        passes: 2
        moves_accepted: 0
        elapsed_ms: 1
        stop_reason: converged
        lower_bound: 5.89
        gap: 0.098
        convergence:
          - phase: construct
            pass: 0
            max_cost: 6.47
            total_cost: 12.94
            moves_accepted: 0
            elapsed_ms: 0
            gap: 0.098
    WarmStartedSolution:
      summary: The answer to WarmStartProblem (convergence shortened).
      value:
        max_cost: 5.8863495173726745
        total_cost: 11.772699034745349
        routes:
          - agent: uav-1
            tasks: [t-2, t-1]
            cost: 5.8863495173726745
          - agent: uav-2
            tasks: [t-4, t-3]
            cost: 5.8863495173726745
        assignment:
          t-1: uav-1
          t-2: uav-1
          t-3: uav-2
          t-4: uav-2
        passes: 2
        moves_accepted: 2
        elapsed_ms: 0
        stop_reason: converged
        lower_bound: 5.8863495173726745
        gap: 0.0
        convergence:
          - phase: polish
            pass: 2
            max_cost: 5.8863495173726745
            total_cost: 11.772699034745349
            moves_accepted: 2
            elapsed_ms: 0
            gap: 0.0
        warm_start:
          max_cost: 24.371630891611243
          total_cost: 24.371630891611243
          unrouted: 1
        changes:
          reassigned:
            - task: t-3
              from: uav-1
              to: uav-2
          inserted: [t-4]
          reordered: [uav-1]
    Evaluation:
      summary: >-
        The answer to EvaluateProblem: the plan as given, its schedule (the pin makes it a fleet
        problem, so costs are durations), and what it breaks.
      value:
        max_cost: 25.591371055276845
        total_cost: 25.591371055276845
        routes:
          - agent: uav-1
            tasks: [t-1, t-2, t-3]
            cost: 25.591371055276845
            distance: 25.591371055276845
            travel_time: 25.591371055276845
            service_time: 0.0
            schedule:
              - {task: t-1, arrival: 2.23606797749979, departure: 2.23606797749979}
              - {task: t-2, arrival: 3.6502815398728847, departure: 3.6502815398728847}
              - {task: t-3, arrival: 13.54977647648455, departure: 13.54977647648455}
          - agent: uav-2
            tasks: []
            cost: 0.0
            distance: 0.0
            travel_time: 0.0
            service_time: 0.0
            schedule: []
        assignment:
          t-1: uav-1
          t-2: uav-1
          t-3: uav-1
        passes: 0
        moves_accepted: 0
        elapsed_ms: 0
        stop_reason: converged
        convergence: []
        violations:
          - code: missing
            task: t-4
            detail: task "t-4" is in no route
          - code: pinned
            task: t-3
            agent: uav-1
            detail: task "t-3" is pinned to agents[1]
