"""Smoke test of the Python client generated from openapi/openapi.json by
openapi-python-client, against a running server: every operation and every representation,
each answer read through the generated code into its declared type (no cast, no
`additional_properties`).

    python3 tests/clients/python_smoke.py http://127.0.0.1:PORT
"""
import json
import pathlib
import sys
from http import HTTPStatus

from mixlogic_client import Client
from mixlogic_client.api.allocation import post_allocate, post_failures
from mixlogic_client.api.mixing import (
    get_mixing,
    get_mixing_csv,
    get_mixing_flixan,
    get_mixing_matlab,
    post_batch,
    post_batch_csv,
    post_batch_ndjson,
    post_mixing,
    post_mixing_csv,
    post_mixing_flixan,
    post_mixing_matlab,
    post_saturation,
)
from mixlogic_client.api.operations import healthz, metrics, readyz
from mixlogic_client.types import UNSET
from mixlogic_client.models import (
    AllocateRequest,
    AllocateResponse,
    BatchPoint,
    BatchRequest,
    BatchResponse,
    BatchSummaryLine,
    FailureWhatIfRequest,
    FailureWhatIfResponse,
    InvalidRequestProblem,
    MixingRequest,
    MixingResponse,
    PointDocument,
    PreconditionFailedProblem,
    RankDeficientProblem,
    SaturationRequest,
    SaturationResponse,
    StatusDocument,
    VehiclePatch,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
# A quadrotor's effectiveness (rows roll, pitch, yaw, az; one column per rotor, commands 0 to
# 9600), stated directly instead of a vehicle.
QUADROTOR = {
    "matrix": [
        [0.0200, -0.0200, -0.0200, 0.0200],
        [0.0140, 0.0140, -0.0140, -0.0140],
        [0.0610, -0.0610, 0.0610, -0.0610],
        [-0.0004, -0.0004, -0.0004, -0.0004],
    ],
    "outputs": [{"name": f"M{i}", "min": 0.0, "max": 9600.0, "unit": "pprz"} for i in range(1, 5)],
}
parsed = 0


def typed(answer, kind, status=HTTPStatus.OK):
    """The parsed answer, after checking its status and that it is a `kind`."""
    global parsed
    assert answer.status_code == status, (answer.status_code, answer.content[:300])
    assert isinstance(answer.parsed, kind), (type(answer.parsed), kind, answer.content[:300])
    parsed += 1
    return answer.parsed


def fixture(name):
    return json.loads((ROOT / "fixtures" / f"{name}.request.json").read_text())


def main(url):
    client = Client(base_url=url, raise_on_unexpected_status=True)
    assert typed(healthz.sync_detailed(client=client), StatusDocument).status == "ok"
    assert typed(readyz.sync_detailed(client=client), StatusDocument).status == "ready"
    assert "mixlogic_cache_hits_total" in typed(metrics.sync_detailed(client=client), str)

    request = MixingRequest.from_dict(fixture("multi_boost_6dof"))
    result = typed(post_mixing.sync_detailed(client=client, body=request), MixingResponse)
    key = result.cache_key
    assert len(result.matrix) == len(result.outputs)
    assert result.diagnostics.max_demand.roll > 0
    for operation, needle in [
        (post_mixing_csv, ","),
        (post_mixing_matlab, "= ["),
        (post_mixing_flixan, "Matrix"),
    ]:
        assert needle in typed(operation.sync_detailed(client=client, body=request), str)
    fetched = get_mixing.sync_detailed(key, client=client)
    assert typed(fetched, MixingResponse).cache_key == key
    for operation in [get_mixing_csv, get_mixing_matlab, get_mixing_flixan]:
        assert typed(operation.sync_detailed(key, client=client), str)
    # Asking for less: the members named, and `cache_key`; the others are absent.
    slim = typed(
        post_mixing.sync_detailed(client=client, body=request, fields="matrix,diagnostics"),
        MixingResponse,
    )
    assert slim.matrix == result.matrix and slim.cache_key == key
    assert slim.outputs is UNSET and slim.effectiveness is UNSET
    slim = typed(get_mixing.sync_detailed(key, client=client, fields="matrix"), MixingResponse)
    assert slim.matrix == result.matrix and slim.diagnostics is UNSET
    # Preconditions: 304 without content on GET, 412 on POST.
    etag = fetched.headers["etag"]
    not_modified = get_mixing.sync_detailed(key, client=client, if_none_match=etag)
    assert not_modified.status_code == HTTPStatus.NOT_MODIFIED and not_modified.content == b""
    assert not_modified.parsed is None
    parsed_conditional = post_mixing.sync_detailed(client=client, body=request, if_none_match=etag)
    typed(parsed_conditional, PreconditionFailedProblem, HTTPStatus.PRECONDITION_FAILED)

    # A rank-deficient refusal, read through its own model.
    deficient = fixture("multi_boost_6dof")
    deficient["vehicle"]["engines"] = deficient["vehicle"]["engines"][:1]
    deficient["dofs"] = ["roll", "pitch", "yaw"]
    refusal = typed(
        post_mixing.sync_detailed(client=client, body=MixingRequest.from_dict(deficient)),
        RankDeficientProblem,
        HTTPStatus.UNPROCESSABLE_ENTITY,
    )
    assert refusal.type_ == "urn:mixlogic:problem:rank-deficient"
    assert refusal.rank < refusal.required_rank and refusal.unreachable and refusal.singular_values
    invalid = fixture("multi_boost_6dof")
    invalid["vehicle"]["mass"] = -1.0
    problem = typed(
        post_mixing.sync_detailed(client=client, body=MixingRequest.from_dict(invalid)),
        InvalidRequestProblem,
        HTTPStatus.UNPROCESSABLE_ENTITY,
    )
    assert problem.errors[0].pointer == "/vehicle/mass"

    base = fixture("shuttle_ascent_3rot")
    demands = [[0.1] + [0.0] * (len(base["dofs"]) - 1)]
    saturation = SaturationRequest.from_dict(
        {"dofs": base["dofs"], "vehicle": base["vehicle"], "demands": demands}
    )
    typed(post_saturation.sync_detailed(client=client, body=saturation), SaturationResponse)
    allocation = AllocateRequest.from_dict(
        {"dofs": base["dofs"], "vehicle": base["vehicle"], "demands": demands, "method": "wls"}
    )
    typed(post_allocate.sync_detailed(client=client, body=allocation), AllocateResponse)
    # Asymmetric limits: an SSME throttled between 65 % and 109 % of nominal thrust.
    limited = json.loads(json.dumps(base))
    for engine in limited["vehicle"]["engines"]:
        if engine["name"].startswith("SSME"):
            engine["throttle"] = {"min_fraction": -0.35, "max_fraction": 0.09}
    asymmetric = typed(
        post_allocate.sync_detailed(
            client=client,
            body=AllocateRequest.from_dict(
                {"dofs": base["dofs"], "vehicle": limited["vehicle"], "demands": demands}
            ),
        ),
        AllocateResponse,
    )
    assert len(asymmetric.results) == 1
    # A stated effectiveness matrix instead of a vehicle, with limits from 0 up.
    quadrotor = typed(
        post_allocate.sync_detailed(
            client=client,
            body=AllocateRequest.from_dict(
                {
                    "dofs": ["roll", "pitch", "yaw", "az"],
                    "effectiveness": QUADROTOR,
                    "method": "wls",
                    "demands": [[1.0, 0.5, 0.0, -10.0]],
                }
            ),
        ),
        AllocateResponse,
    )
    commands = quadrotor.results[0].commands
    assert len(commands) == 4 and all(-1e-9 <= c <= 9600.0 + 1e-9 for c in commands), commands
    mixed_quadrotor = typed(
        post_mixing.sync_detailed(
            client=client,
            body=MixingRequest.from_dict(
                {"dofs": ["roll", "pitch", "yaw", "az"], "effectiveness": QUADROTOR}
            ),
        ),
        MixingResponse,
    )
    assert [output.effector for output in mixed_quadrotor.outputs] == ["M1", "M2", "M3", "M4"]
    what_if = FailureWhatIfRequest.from_dict({"dofs": base["dofs"], "vehicle": base["vehicle"]})
    typed(post_failures.sync_detailed(client=client, body=what_if), FailureWhatIfResponse)
    # Losing any rotor leaves the quadrotor rank deficient: each case's max_demand is null,
    # which its declared type must hold.
    rotor_lost = FailureWhatIfRequest.from_dict(
        {"dofs": ["roll", "pitch", "yaw", "az"], "effectiveness": QUADROTOR}
    )
    rotors = typed(post_failures.sync_detailed(client=client, body=rotor_lost), FailureWhatIfResponse)
    assert rotors.cases and all(case.max_demand is None for case in rotors.cases), rotors

    # A trajectory with typed patches, the last point refused in place.
    batch = BatchRequest.from_dict({"dofs": base["dofs"], "vehicle": base["vehicle"]})
    batch.points = [
        BatchPoint(t=55.0),
        BatchPoint(t=56.0, patch=VehiclePatch(mass=98000.0)),
        BatchPoint(t=57.0, patch=VehiclePatch(mass=-1.0)),
    ]
    document = typed(post_batch.sync_detailed(client=client, body=batch), BatchResponse)
    assert [point.t for point in document.results] == [55.0, 56.0, 57.0]
    assert isinstance(document.results[2].error, InvalidRequestProblem)
    assert document.results[2].error.errors[0].pointer == "/points/2/patch/mass"
    assert document.summary.least_authority.roll.max_demand > 0
    lines = typed(post_batch_ndjson.sync_detailed(client=client, body=batch), str).splitlines()
    points = [PointDocument.from_dict(json.loads(line)) for line in lines[:-1]]
    summary = BatchSummaryLine.from_dict(json.loads(lines[-1]))
    assert [point.t for point in points] == [55.0, 56.0, 57.0]
    assert summary.summary.points == 3 and summary.summary.invalid == 1
    rows = typed(post_batch_csv.sync_detailed(client=client, body=batch), str).splitlines()
    assert rows[0].startswith("t,output,") and rows[0].endswith(",error"), rows[0]
    assert rows[-1].startswith("57,,") or rows[-1].startswith("57.0,,"), rows[-1]

    # Burnout and a failure along a trajectory: an engine off at a point, its rows kept as
    # zeros; a point with its own failures; members selected per point.
    engine = base["vehicle"]["engines"][0]["name"]
    burnout = BatchRequest.from_dict(
        {
            "dofs": base["dofs"],
            "vehicle": base["vehicle"],
            "points": [
                {"t": 0.0},
                {"t": 1.0, "patch": {"engines": [
                    dict(e, thrust=0.0) if e["name"] == engine else e
                    for e in base["vehicle"]["engines"]
                ]}},
                {"t": 2.0, "failures": [{"effector": engine, "mode": "off"}]},
            ],
        }
    )
    trajectory = typed(
        post_batch.sync_detailed(client=client, body=burnout, fields="matrix,outputs"),
        BatchResponse,
    )
    first, off, failed = trajectory.results
    assert len(off.matrix) == len(first.matrix)
    assert all(value == 0.0 for value in off.matrix[0]) and off.outputs[0].off is True
    assert failed.outputs[0].failed is True and failed.diagnostics is UNSET
    print(f"python client: {parsed} calls parsed into their declared types")


if __name__ == "__main__":
    main(sys.argv[1])
