"""Dynamic task planning over HTTP: the robot asks for its next action and reports the
result (paper §5).

Decisions run in the thread pool: they query the rules and write the knowledge base.
"""

from __future__ import annotations

from fastapi import APIRouter, Path, Request, Response, status
from starlette.concurrency import run_in_threadpool

from artprof_server.access import Role
from artprof_server.api.deps import ServicesDep, role
from artprof_server.api.schemas.common import body_example, error_responses, model_example
from artprof_server.api.schemas.plans import (
    CreatePlan,
    NextAction,
    PlanCreated,
    PlanDeleted,
    PlanDetail,
    PlanList,
    PlanSummary,
    ReportResult,
    StepPictureStored,
)
from artprof_server.planning import Planner
from artprof_server.planning.pictures import MAX_PICTURE_BYTES
from artprof_server.services import Services

# Documented here, not in app.py: the app adds the token check to this whole router.
router = APIRouter(tags=["plans"], responses=error_responses(401, 403))

PlanId = Path(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")


def planner_of(services: Services) -> Planner:
    return services.planner


@router.post(
    "/plans",
    operation_id="createPlan",
    status_code=status.HTTP_201_CREATED,
    response_model=PlanCreated,
    responses=error_responses(400, 404, 422),
    openapi_extra=role(Role.WRITE) | body_example(model_example(CreatePlan)),
)
async def create_plan(body: CreatePlan, services: ServicesDep) -> PlanCreated:
    """Instantiate a task class as temporary knowledge and decide its first step."""
    planner = planner_of(services)
    created = await run_in_threadpool(
        lambda: planner.create(
            body.task,
            obj=body.object,
            location=body.location,
            maxlen=body.maxlen,
            retries=body.retries,
        )
    )
    return PlanCreated.of(created)


@router.get(
    "/plans",
    operation_id="listPlans",
    response_model=PlanList,
    openapi_extra=role(Role.READ),
)
def list_plans(services: ServicesDep) -> PlanList:
    return PlanList(plans=[PlanSummary.of(s) for s in planner_of(services).summaries()])


@router.get(
    "/plans/{plan_id}",
    operation_id="getPlan",
    response_model=PlanDetail,
    responses=error_responses(404, 422),
    openapi_extra=role(Role.READ),
)
def get_plan(services: ServicesDep, plan_id: str = PlanId) -> PlanDetail:
    """The plan with every executed step, its outcome and reason."""
    return PlanDetail.of(planner_of(services).get(plan_id))


@router.get(
    "/plans/{plan_id}/next",
    operation_id="nextAction",
    response_model=NextAction,
    response_model_exclude_none=True,
    responses=error_responses(404, 422),
    openapi_extra=role(Role.READ),
)
def next_action(services: ServicesDep, plan_id: str = PlanId) -> NextAction:
    """The step to execute now (the same one until its result is reported), or done."""
    return NextAction.of(planner_of(services).next(plan_id))


@router.post(
    "/plans/{plan_id}/actions/{step}/result",
    operation_id="reportResult",
    response_model=NextAction,
    response_model_exclude_none=True,
    responses=error_responses(400, 404, 409, 422),
    openapi_extra=role(Role.WRITE) | body_example(model_example(ReportResult)),
)
async def report_result(
    body: ReportResult, services: ServicesDep, step: int, plan_id: str = PlanId
) -> NextAction:
    """Report the outcome of step ``step`` (with what the robot sees and knows now);
    returns the next step. 409 when ``step`` is not the current one."""
    planner = planner_of(services)
    facts = [t.model_dump() for t in body.facts] if body.facts else None
    state = await run_in_threadpool(
        lambda: planner.report(
            plan_id,
            step,
            body.status,
            detections=body.detections,
            facts=facts,
            reason=body.reason,
        )
    )
    return NextAction.of(state)


@router.delete(
    "/plans/{plan_id}",
    operation_id="deletePlan",
    response_model=PlanDeleted,
    responses=error_responses(404, 422),
    openapi_extra=role(Role.WRITE),
)
def delete_plan(services: ServicesDep, plan_id: str = PlanId) -> PlanDeleted:
    """Forget the plan and remove its temporary knowledge."""
    return PlanDeleted.of(planner_of(services).delete(plan_id))


_PNG = {"content": {"image/png": {"schema": {"type": "string", "format": "binary"}}}}


@router.put(
    "/plans/{plan_id}/steps/{step}/picture",
    operation_id="putStepPicture",
    response_model=StepPictureStored,
    responses=error_responses(400, 404, 422),
    openapi_extra=role(Role.WRITE) | {"requestBody": {"required": True, **_PNG}},
)
async def put_step_picture(
    request: Request, services: ServicesDep, step: int, plan_id: str = PlanId
) -> StepPictureStored:
    """Keep a PNG of an executed step (what the robot's camera saw), shown beside the
    step in the plan's trace. 404 for a step that has not been reported yet."""
    # Read at most one byte past the limit: a huge body is refused, not buffered.
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > MAX_PICTURE_BYTES:
            break
    size = services.pictures.put(plan_id, step, bytes(data))
    return StepPictureStored(plan=plan_id, step=step, bytes=size)


@router.get(
    "/plans/{plan_id}/steps/{step}/picture",
    operation_id="getStepPicture",
    response_class=Response,
    responses={200: _PNG, **error_responses(404, 422)},
    openapi_extra=role(Role.READ),
)
def get_step_picture(services: ServicesDep, step: int, plan_id: str = PlanId) -> Response:
    """The PNG the robot sent for this step (404 when it sent none)."""
    return Response(services.pictures.get(plan_id, step), media_type="image/png")
