-- 0002 (PostgreSQL), as in ../0002_provenance.sql: provenance for a fleet, and confirmations.
-- Who approved (operator), where (host, robot) and which provider proposed each entry; rows from
-- before this migration have them empty. The first approval of a key keeps the row; a later
-- approval of the same key is recorded in `confirmations` (same = 1 when it approved the same
-- plan or fixes).
ALTER TABLE known_plans ADD COLUMN operator TEXT NOT NULL DEFAULT '';
ALTER TABLE known_plans ADD COLUMN host     TEXT NOT NULL DEFAULT '';
ALTER TABLE known_plans ADD COLUMN robot    TEXT NOT NULL DEFAULT '';
ALTER TABLE known_plans ADD COLUMN provider TEXT NOT NULL DEFAULT '';
ALTER TABLE known_flaws ADD COLUMN operator TEXT NOT NULL DEFAULT '';
ALTER TABLE known_flaws ADD COLUMN host     TEXT NOT NULL DEFAULT '';
ALTER TABLE known_flaws ADD COLUMN robot    TEXT NOT NULL DEFAULT '';
ALTER TABLE known_flaws ADD COLUMN provider TEXT NOT NULL DEFAULT '';

CREATE TABLE IF NOT EXISTS confirmations (
    kind        TEXT    NOT NULL CHECK (kind IN ('plan', 'flaw')),
    signature   TEXT    NOT NULL,
    domain_fp   TEXT    NOT NULL,
    operator    TEXT    NOT NULL,
    host        TEXT    NOT NULL,
    robot       TEXT    NOT NULL,
    approved_by TEXT    NOT NULL CHECK (length(trim(approved_by)) > 0),
    approved_at TEXT    NOT NULL,
    provider    TEXT    NOT NULL,
    model       TEXT,
    same        BOOLEAN NOT NULL,
    PRIMARY KEY (kind, signature, domain_fp, operator, host, robot, approved_at)
);
CREATE INDEX IF NOT EXISTS known_plans_operator ON known_plans (operator);
CREATE INDEX IF NOT EXISTS known_flaws_operator ON known_flaws (operator);
