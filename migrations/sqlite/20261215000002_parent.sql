-- A re-planned job names the job it was re-planned from (POST /v1/jobs/{id}/replan); NULL for
-- every other job. No foreign key: the parent may expire or be deleted before its child.
ALTER TABLE jobs ADD COLUMN parent TEXT;
