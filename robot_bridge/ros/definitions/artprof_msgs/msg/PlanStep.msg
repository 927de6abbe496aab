# What a plan asks of the robot now (GET /plans/{id}/next of the HTTP API).
# done=false: execute `action_type` on `object` (to `location`) with `service_name`,
#   then report the outcome for `step` with ReportResult.
# done=true: the plan has ended; `status` says how (succeeded / failed), `reason` why.
bool done
string status
int32 step
string action
string action_type
string object
string location
string operator
string service_name
float64 similarity
string reason
int32 depth
int32 attempt
# The server's whole reply as JSON (every field above and any the server adds).
string json
